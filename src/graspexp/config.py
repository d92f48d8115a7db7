"""The project's conf/ composed as run.py composes it, for scripts, notebooks and tests: `compose(["gripper=two"])`,
or `scene([...])` for its checked settings and built components.

The settings dataclasses and the components' declared parameters are the one source of every key and default:
`register_schemas` stores them in Hydra's ConfigStore as structured-config schemas, `conf/config.yaml` starts from
the root one and each component option names its type's (`- /schema/gripper/urdf_gripper@_here_`), so a YAML option
carries only what differs, a key left out takes the declared default, every declared key can be set without `+`,
and a key that is not declared is refused as Hydra composes. The schemas' fields are untyped: a value's type and
bounds are checked by `Settings.from_config`, whose one-line errors name the key, the value and what is allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import inspect
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from graspexp.core.errors import ConfigError
from graspexp.core.registry import import_plugins
from graspexp.core.settings import as_config, declared_fields, parsed_overrides

if TYPE_CHECKING:
    from omegaconf import DictConfig

    from graspexp.stages.scene import Scene

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
ROOT_SCHEMA = "settings_schema"  # conf/config.yaml's first default
SCHEMA_GROUP = "schema"  # schema/<group>/<type>: a component type's parameters, named by its options
OPTION_NAME = "${hydra:runtime.choices.%s}"  # a component's name unless its option sets one: the option's own


def compose(overrides: Sequence[str] = (), config_dir: Path = CONF_DIR) -> DictConfig:
    """The composed config with these command-line overrides (Hydra's syntax), from the project's conf/, each
    component's name resolved as a run resolves it (the option's, unless set)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf, open_dict

    import_plugins(plugins_in(overrides))  # their types' schemas, which options name, stored before composing
    register_schemas()
    with initialize_config_dir(config_dir=str(config_dir), version_base="1.3"):
        cfg = hydra_compose(config_name="config", overrides=list(overrides), return_hydra_config=True)
    HydraConfig.instance().set_config(cfg)  # what `${hydra:runtime.choices.<group>}` reads, as in a run
    with open_dict(cfg):
        del cfg["hydra"]
        for key in _option_names(OmegaConf.to_container(cfg, resolve=False)):  # resolved now: the next compose
            OmegaConf.update(cfg, key, OmegaConf.select(cfg, key))  # sets another Hydra config
    return cfg


def plugins_in(arguments: Sequence[str]) -> list[str]:
    """The `plugins=[...]` a command line gives (any other way of setting them is read once composed)."""
    given = [argument for argument in arguments if "=" in argument and argument.lstrip("+~").startswith("plugins=")]
    found: list[str] = []
    for override in parsed_overrides(given):
        value = override.value()
        found += [str(item) for item in (value if isinstance(value, list) else [value])]
    return found


def _option_names(node: Any, prefix: str = "") -> Iterator[str]:
    """The dotted keys of a composed config, read unresolved, whose value is a name left to its option."""
    for key, value in node.items():
        if isinstance(value, dict):
            yield from _option_names(value, f"{prefix}{key}.")
        elif isinstance(value, str) and value.startswith(OPTION_NAME.split("%")[0]):
            yield f"{prefix}{key}"


def scene(overrides: Sequence[str] = (), config_dir: Path = CONF_DIR) -> Scene:
    """A scene's checked settings and its components, built once, from command-line overrides:
    `scene(["gripper=panda", "object=mug"]).gripper.geometry`."""
    from graspexp.stages.scene import Scene
    from graspexp.stages.settings import Settings

    return Scene(Settings.from_config(compose(overrides, config_dir)))


_stored: list[tuple[Any, ...]] = []  # what the ConfigStore holds: the registered types and stages it was made of


def register_schemas() -> None:
    """Store the root schema and one per component type in Hydra's ConfigStore, once for the types and stages
    registered (again when more are: a researcher's own, graspexp.core.registry)."""
    from hydra.core.config_store import ConfigStore

    from graspexp.stages.settings import COMPONENTS, OWN, Settings
    from graspexp.stages.stage import STAGES, stage_sections

    registered = (*((group, tuple(registry.names())) for group, registry in COMPONENTS.items()), tuple(STAGES.names()))
    if _stored == [registered]:
        return
    store = ConfigStore.instance()
    components = {name: dataclasses.field(default=None) for name in COMPONENTS}
    stages = {name: dataclasses.field(default_factory=_schema(name, kind)) for name, kind in stage_sections().items()}
    store.store(name=ROOT_SCHEMA, node=_schema("settings", Settings, skip=OWN, extra={**components, **stages}))
    for group, registry in COMPONENTS.items():
        for name in registry.names():
            extra = {"type": dataclasses.field(default=name), "name": dataclasses.field(default=OPTION_NAME % group)}
            node = _schema(name, registry.get(name), skip=registry.runtime, extra=extra)
            store.store(group=f"{SCHEMA_GROUP}/{group}", name=name, node=node)
    _stored[:] = [registered]


def schema_defaults(target: Any, skip: Sequence[str] = ()) -> dict[str, Any]:
    """Each declared key of a settings dataclass or a component -> its default as plain config data
    (`inspect.Parameter.empty` where it has none)."""
    return {name: as_config(field.default) for name, field in declared_fields(target).items() if name not in skip}


def _schema(name: str, target: Any, skip: Sequence[str] = (), extra: Mapping[str, Any] | None = None) -> type:
    """An untyped dataclass with `target`'s keys and defaults; a section that is a settings dataclass itself
    becomes a nested schema, so its keys are known too."""
    fields: list[tuple[str, Any, Any]] = [(key, Any, value) for key, value in (extra or {}).items()]
    for key, declared in declared_fields(target).items():
        if key in skip or key in (extra or {}):
            continue
        if dataclasses.is_dataclass(declared.kind):
            nested = _schema(key, declared.kind)
            fields.append((key, Any, dataclasses.field(default_factory=nested)))
        else:
            fields.append((key, Any, _field(as_config(declared.default))))
    return dataclasses.make_dataclass(name, fields)


def _field(value: Any) -> Any:
    from omegaconf import MISSING

    if value is inspect.Parameter.empty:
        return dataclasses.field(default=MISSING)
    if isinstance(value, (list, dict)):
        return dataclasses.field(default_factory=lambda: copy.deepcopy(value))
    return dataclasses.field(default=value)


def check_keys(arguments: Sequence[str], config_dir: Path = CONF_DIR) -> None:
    """A ConfigError for the first command-line override of a key the config does not declare, with the closest
    declared keys, before Hydra answers it with advice to append it (`+key=...`), which is never what a typo
    meant. Keys inside free-form mappings (a classifier's params) or lists, `+`/`~` overrides and whatever Hydra
    itself refuses (an unknown option, bad syntax) are Hydra's to judge. A key a swept group gives only some of
    its options is judged against each of them."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    given = [argument for argument in arguments if "=" in argument and argument[0] != "-"]
    for argument in given:
        key, _, value = argument.partition("=")
        if value.startswith("~") and not key.startswith("~"):  # the shell leaves it; Hydra's parser refuses it
            raise ConfigError(key.lstrip("+"), value, f"a path Hydra's command line can read: {key}=$HOME"
                              f"{value[1:]}, or \"{key}='{value}'\" (quoted for the shell and for Hydra)")
    try:
        overrides = parsed_overrides(given)
        keys = [(o, argument.split("=", 1)[1] if o.is_sweep_override() else o.value())
                for o, argument in zip(overrides, given)
                if not o.key_or_group.startswith("hydra") and not (o.is_add() or o.is_delete() or o.is_force_add())
                and not (config_dir / o.key_or_group).is_dir()]
        if not keys:
            return
        choices = {o.key_or_group: list(o.sweep_string_iterator()) if o.is_sweep_override() else [str(o.value())]
                   for o in overrides if (config_dir / o.key_or_group).is_dir()}
        configs = [compose([f"{group}={options[0]}" for group, options in choices.items()], config_dir)]
        for group, options in choices.items():  # each other option of a swept group, the rest at their first
            configs += [compose([f"{other}={values[0] if other != group else option}"
                                 for other, values in choices.items()], config_dir) for option in options[1:]]
    except (HydraException, OmegaConfBaseException):
        return  # Hydra's own message says what is wrong
    for override, value in keys:
        if any(_declared(cfg, override.key_or_group) for cfg in configs):
            continue
        close = difflib.get_close_matches(override.key_or_group, sorted(_keys(configs[0])), n=3, cutoff=0.6)
        hint = f"did you mean {' or '.join(close)}?" if close else "no declared key is close;"
        raise ConfigError(override.key_or_group, value, f"a declared config key ({hint} every key is in "
                          "docs/reference/config.md)")


def set_sections(overrides: Sequence[str]) -> set[str]:
    """The top-level sections command-line overrides choose or set (`gripper=two`, `object.mass=0.2`), leaving out
    Hydra's own and the keys that do not change a scene (where generated files go, whether a window shows it)."""
    from graspexp.stages.scene import NOT_SCENE

    return {o.key_or_group.split(".")[0] for o in parsed_overrides(overrides) if not o.key_or_group.startswith("hydra")
            and o.key_or_group.rpartition(".")[2] not in NOT_SCENE}


def _declared(cfg: Any, key: str) -> bool:
    """The key is in the composed config, or inside a free-form mapping or a list there, which take any key."""
    from omegaconf import DictConfig, ListConfig, OmegaConf

    parent, _, leaf = key.rpartition(".")
    node = OmegaConf.select(cfg, parent, default=None, throw_on_missing=False) if parent else cfg
    if isinstance(node, ListConfig):
        return leaf.isdigit()
    return isinstance(node, DictConfig) and (leaf in node.keys() or (parent != "" and OmegaConf.get_type(node) is dict))


def _keys(node: Any, prefix: str = "") -> Iterator[str]:
    """Every dotted key of a composed config (a value still missing, `???`, included), read unresolved."""
    from omegaconf import OmegaConf

    values = OmegaConf.to_container(node, resolve=False) if OmegaConf.is_config(node) else node
    for key, child in values.items():
        path = f"{prefix}{key}"
        yield path
        if isinstance(child, dict):
            yield from _keys(child, f"{path}.")

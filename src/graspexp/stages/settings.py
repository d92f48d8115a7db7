"""The composed config, checked and typed once: the stages read these settings, never the DictConfig.

Each section is a dataclass declared by the layer that uses it (the protocol by the trial, the training
scheme by the train stage), its bounds beside its fields; a stage's sections are those it declares
(graspexp.stages.stage), read as `settings.<section>`. The component sections (gripper, object, sampler, camera,
features, classifier, executor) stay mappings of a registered `type` and its parameters, checked against that component's
declared constructor. A bad value fails here, before anything is simulated, written or logged.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, is_dataclass
from typing import Annotated, Any

from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from graspexp.core.errors import ConfigError
from graspexp.core.registry import Registry, import_plugins
from graspexp.core.settings import NO_SPEC, Spec, check_value, declared_fields, plain, settings_from
from graspexp.execution.registries import EXECUTORS
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.sim.physics import PhysicsSettings
from graspexp.sim.registries import CAMERAS, GRIPPERS, OBJECTS, SAMPLERS, SCENES
from graspexp.sim.render import RenderSettings
from graspexp.sim.trial import GraspProtocol
from graspexp.stages.stage import stage_sections
from graspexp.tracking.tracker import TrackingSettings

COMPONENTS: dict[str, Registry] = {"gripper": GRIPPERS, "object": OBJECTS, "sampler": SAMPLERS, "camera": CAMERAS,
                                   "scene": SCENES, "features": FEATURES, "classifier": CLASSIFIERS,
                                   "executor": EXECUTORS}


@dataclass(frozen=True)
class PathSettings:
    """Every filesystem root graspexp writes under, relative to the directory run.py starts in; their values are
    conf/paths' alone."""

    outputs: Annotated[str, Spec("runs, sweeps, generated files and the local MLflow store")]
    runs: Annotated[str, Spec("single runs' directories")]
    multirun: Annotated[str, Spec("sweeps' directories")]
    assets: Annotated[str, Spec("files graspexp generates (loadable URDF copies, generated hands, mesh "
                                "decompositions), shared by runs and workers")]


@dataclass(frozen=True)
class Settings:
    """One job's settings. `config`: the resolved config as composed (without `hydra`), for the record."""

    seed: Annotated[int, Spec("every random draw flows from it", ge=0, le=2**32 - 1)]
    stage: Annotated[str, Spec("what the job runs: a stage, or all (collect, train, evaluate); every stage is in "
                               "docs/reference/stages-and-files.md")]
    gripper: Annotated[dict[str, Any], Spec("a registered gripper type and its parameters")]
    object: Annotated[dict[str, Any], Spec("a registered object type and its parameters")]
    sampler: Annotated[dict[str, Any], Spec("a registered sampler type and its parameters")]
    camera: Annotated[dict[str, Any], Spec("what the planner sees of the object: depth views and their noise, or "
                                           "none (its full surface)")]
    scene: Annotated[dict[str, Any], Spec("what stands on the table of stage=declutter: one object alone (single), or "
                                          "a table of several (pile, packed)")]
    features: Annotated[dict[str, Any], Spec("a registered feature set and its parameters")]
    classifier: Annotated[dict[str, Any], Spec("a registered classifier, its params and grid")]
    executor: Annotated[dict[str, Any], Spec("how every stage that simulates runs its trials: here, in a process "
                                             "pool, on a Ray cluster; and how many workers")]
    sim: PhysicsSettings
    protocol: GraspProtocol
    render: RenderSettings
    tracking: TrackingSettings
    paths: PathSettings
    plugins: Annotated[tuple[str, ...], Spec(
        "modules of your own that register component types or stages, imported before anything else is read: "
        "dotted module names, .py files or folders of them (docs/how-to/extend.md)",
        allowed="a list of module names or paths")] = ()
    stages: dict[str, Any] = field(default_factory=dict, repr=False)  # each stage's sections, by name (`collect`)
    config: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def __getattr__(self, name: str) -> Any:
        """A stage's section by its name: `settings.train`."""
        sections = self.__dict__.get("stages", {})
        if name in sections:
            return sections[name]
        raise AttributeError(f"no settings section {name!r}")

    @classmethod
    def from_config(cls, cfg: DictConfig | Mapping[str, Any]) -> Settings:
        """Check every key of the composed config and build the settings; the first bad value is a ConfigError."""
        values = _resolved(cfg)
        lookup = _lookup(values)
        plugins = values.get("plugins") or []
        check_value("plugins", plugins, tuple[str, ...], NO_SPEC, lookup)
        import_plugins(plugins)  # before any type or stage is looked up
        stages = stage_sections()
        known = {*(name for name in declared_fields(cls) if name not in OWN), *stages}
        for key, value in values.items():
            if key not in known:
                raise ConfigError(key, value, f"one of the top-level keys {', '.join(sorted(known))}")
        built: dict[str, Any] = {}
        for name, declared in declared_fields(cls).items():
            if name in OWN:
                continue
            value = values.get(name)
            if name in COMPONENTS:
                COMPONENTS[name].check(value or {}, lookup)
                built[name] = dict(value)
            elif is_dataclass(declared.kind):
                built[name] = settings_from(declared.kind, value, name, lookup)
            else:
                check_value(name, value, declared.kind, declared.spec, lookup)
                built[name] = value
        sections = {name: settings_from(kind, values.get(name), name, lookup) for name, kind in stages.items()}
        return cls(**built, stages=sections, config=values)


OWN = ("stages", "config")  # fields of Settings that are no config key of its own


def sections() -> dict[str, type]:
    """Every settings section's dataclass, by name: the job's own (sim, protocol, ...), then each stage's."""
    own = {name: field.kind for name, field in declared_fields(Settings).items()
           if name not in OWN and is_dataclass(field.kind)}
    return {**own, **stage_sections()}


def _resolved(cfg: DictConfig | Mapping[str, Any]) -> dict[str, Any]:
    try:
        return {key: _home_expanded(value) for key, value in plain(cfg).items() if key != "hydra"}
    except OmegaConfBaseException as error:  # e.g. an interpolation naming a key that does not exist
        raise ConfigError(error.full_key or "config", str(error).splitlines()[0], "a value that resolves") from error


def _home_expanded(value: Any) -> Any:
    """`value` with every path that starts with `~` (a folder of meshes, a model, a run to resume) under the home
    folder it names, as a shell would have written it."""
    if isinstance(value, str) and value.startswith("~"):
        return os.path.expanduser(value)
    if isinstance(value, Mapping):
        return {key: _home_expanded(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_home_expanded(item) for item in value]
    return value


def _lookup(values: Mapping[str, Any]) -> Any:
    """A dotted key -> its value in the config (None when absent), for bounds that name other settings."""

    def find(key: str) -> Any:
        node: Any = values
        for part in key.split("."):
            if not isinstance(node, Mapping) or part not in node:
                return None
            node = node[part]
        return node

    return find

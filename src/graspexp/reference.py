"""The config reference, generated from the declarations the schemas are made of (graspexp.config) so it cannot
drift: every key with its type, unit, default (as conf/ ships it) and meaning, every registered component type,
and every option with its parameters and the keys it sets. The guides' tables of groups, options and registries
(README.md, docs/getting-started.md, docs/how-to/extend.md) are generated blocks too, between
`<!-- generated: NAME -->` and `<!-- end generated -->` lines, so a new option file or type shows there without
anyone remembering to add it.

    python -m graspexp.reference docs/reference/config.md     # the config reference
    python -m graspexp.reference --pages                      # the guides' generated blocks, in place

Tests compare the committed pages with fresh ones.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import functools
import inspect
import json
import re
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from graspexp.config import CONF_DIR, compose
from graspexp.core.registry import Registry
from graspexp.core.settings import Field, allowed_text, declared_fields, describe
from graspexp.stages.settings import COMPONENTS, OWN, Settings, sections
from graspexp.stages.stage import STAGES, stage_named

OTHER_GROUPS = ("debug", "experiment", "hydra/launcher")
# The groups a newcomer picks options from, in the guides' order.
OPTION_GROUPS = (*COMPONENTS, "protocol", "sim", "debug", "experiment")
ROOT = CONF_DIR.parent
PAGES = ("README.md", "docs/getting-started.md", "docs/how-to/extend.md", "docs/components.md",
         "docs/reference/stages-and-files.md")  # the guides with generated blocks
BLOCK = re.compile(r"(<!-- generated: (?P<name>[a-z]+) -->\n).*?(?=<!-- end generated -->)", re.DOTALL)


def shipped(overrides: list[str]) -> dict[str, Any]:
    """The composed config as written in conf/ (interpolations kept), without Hydra's own node."""
    return copy.deepcopy(_shipped(tuple(overrides)))


@functools.cache
def _shipped(overrides: tuple[str, ...]) -> dict[str, Any]:
    values = OmegaConf.to_container(compose(list(overrides)), resolve=False)
    values.pop("hydra", None)
    return values


def options(group: str) -> list[str]:
    return sorted(path.stem for path in (CONF_DIR / group).glob("*.yaml"))


def _value(value: Any) -> str:
    if value is inspect.Parameter.empty:
        return "required"
    text = json.dumps(value) if not isinstance(value, str) else value
    return f"`{text}`"


def _row(key: str, field: Field, default: Any) -> str:
    cells = [f"`{key}`", describe(field.kind), field.spec.unit, _value(default), allowed_text(field.spec),
             field.spec.doc]
    return "| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |"


def _table(rows: list[str]) -> list[str]:
    return ["| key | type | unit | default | allowed | what it is |", "|---|---|---|---|---|---|", *rows, ""]


def _set_keys(path: Path) -> list[str]:
    """The keys an option file sets itself (the rest are its schema's defaults or another option's)."""
    return [key for key in OmegaConf.load(path) if key != "defaults"]


def _sets(group: str, option: str) -> str:
    keys = _set_keys(CONF_DIR / group / f"{option}.yaml")
    return f"Sets {', '.join(f'`{key}`' for key in keys)}; the other keys are defaults." if keys else \
        "Sets no key: every value is a default."


def option_type(group: str, option: str) -> str:
    """The registered type a component option names."""
    return shipped([f"{group}={option}"])[group]["type"]


def _types(group: str, registry: Registry) -> list[str]:
    """The registered types of a group: where each lives, what it is, which options use it."""
    users: dict[str, list[str]] = {}
    for option in options(group):
        users.setdefault(option_type(group, option), []).append(f"`{option}`")
    rows = ["| type | defined in | what it is | options |", "|---|---|---|---|"]
    for name in registry.names():
        factory = registry.get(name)
        doc = (inspect.getdoc(factory) or "").split("\n\n")[0].replace("\n", " ").replace("|", "\\|")
        rows.append(f"| `{name}` | `{factory.__module__}` | {doc} | {', '.join(users.get(name, [])) or '-'} |")
    return [*rows, ""]


def _header(path: Path) -> list[str]:
    """The comment lines an option file opens with, without `#` and Hydra's package line."""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        if "@package" not in line:
            lines.append(line.lstrip("# ").strip())
    return lines


def _is_usage(line: str) -> bool:
    return line.startswith("python ")


def _first_comment(path: Path) -> str:
    """The comment an option file opens with, as one line (its usage lines left out)."""
    return " ".join(line for line in _header(path) if not _is_usage(line))


def summary(path: Path) -> str:
    """An option file's first header sentence: what the guides' tables say it is. A sentence that ends in a colon
    before a usage line (`in one command:`) ends with that command."""
    lines = _header(path)
    usage = next((i for i, line in enumerate(lines) if _is_usage(line)), len(lines))
    text = re.split(r"(?<=\.)\s+(?=[A-Z(`])", " ".join(lines[:usage]), maxsplit=1)[0]
    if text.endswith(":") and usage < len(lines):
        text += " `" + re.split(r"\s{2,}", lines[usage])[0] + "`"
    return text.replace("|", "\\|")


def default_options() -> dict[str, str]:
    """Each group's option in conf/config.yaml's defaults list (groups left out by default are absent)."""
    entries = OmegaConf.load(CONF_DIR / "config.yaml").defaults
    return {key: value for entry in entries if isinstance(entry, DictConfig) for key, value in entry.items()
            if isinstance(value, str)}


def _option_name(group: str, option: str, defaults: dict[str, str]) -> str:
    return f"`{option}`" + (" (default)" if defaults.get(group) == option else "")


def groups_table() -> str:
    """One line per group a newcomer chooses from: its options and registered types (the README's form, short
    because the README must stay a guide; getting-started has each option's sentence)."""
    defaults = default_options()
    rows = ["| group | options | registered types |", "|---|---|---|"]
    for group in OPTION_GROUPS:
        types = ", ".join(f"`{name}`" for name in COMPONENTS[group].names()) if group in COMPONENTS else "-"
        rows.append(f"| `{group}` | {', '.join(_option_name(group, option, defaults) for option in options(group))} "
                    f"| {types} |")
    return "\n".join(rows) + "\n"


def options_table() -> str:
    """Every option of every group a newcomer chooses from: its registered type (for a component) and what it is."""
    defaults = default_options()
    rows = ["| group | option | type | what it is |", "|---|---|---|---|"]
    for group in OPTION_GROUPS:
        for number, option in enumerate(options(group)):
            kind = f"`{option_type(group, option)}`" if group in COMPONENTS else "-"
            name = _option_name(group, option, defaults)
            rows.append(f"| {f'`{group}`' if number == 0 else ''} | {name} | {kind} | "
                        f"{summary(CONF_DIR / group / f'{option}.yaml')} |")
    return "\n".join(rows) + "\n"


def _registry_home(registry: Registry) -> str:
    """Where a registry is defined: the name a `registries` module of graspexp gives it."""
    for module_name, module in sorted(sys.modules.items()):
        if module_name.startswith("graspexp.") and module_name.endswith(".registries"):
            for name, value in vars(module).items():
                if value is registry:
                    return f"`{name}` in `{module_name}`"
    raise LookupError(f"no graspexp registries module defines the {registry.group} registry")


def registries_table() -> str:
    """Each component group's registry and its registered types with the module each is defined in: where a new
    type goes."""
    rows = ["| group | registry | registered types, by the module they are defined in |", "|---|---|---|"]
    for group, registry in COMPONENTS.items():
        modules: dict[str, list[str]] = {}
        for name in registry.names():
            modules.setdefault(registry.get(name).__module__, []).append(f"`{name}`")
        types = "; ".join(f"{', '.join(names)} in `{module}`" for module, names in sorted(modules.items()))
        rows.append(f"| `{group}` | {_registry_home(registry)} | {types} |")
    return "\n".join(rows) + "\n"


def _length(value: Any) -> str:
    return "-" if value is None else f"{float(value):g} m"


def grippers_table() -> str:
    """Every gripper option: its type, what it is, and the hand geometry samplers read, as the built hand has it."""
    rows = ["| option | type | what it is | opening | finger depth | closes along |", "|---|---|---|---|---|---|"]
    for option in options("gripper"):
        settings = Settings.from_config(compose([f"gripper={option}"]))
        with tempfile.TemporaryDirectory() as folder:  # a generated hand's URDF, written and thrown away
            geometry = COMPONENTS["gripper"].build(settings.gripper, physics=settings.sim, cache_dir=folder).geometry
        axis = "none" if geometry.closing_axis is None else \
            "TCP " + "xyz"[int(max(range(3), key=lambda i: abs(geometry.closing_axis[i])))]
        rows.append(f"| `{option}` | `{settings.gripper['type']}` | {summary(CONF_DIR / 'gripper' / f'{option}.yaml')} "
                    f"| {_length(geometry.max_opening)} | {_length(geometry.finger_depth)} | {axis} |")
    return "\n".join(rows) + "\n"


def objects_table() -> str:
    """Every single-object option: its type, what it is, its scale, how it rests and where a grasp's TCP stops."""
    rows = ["| option | type | what it is | scale | rest | approach depth |", "|---|---|---|---|---|---|"]
    for option in options("object"):
        values = shipped([f"object={option}"])["object"]
        factory = COMPONENTS["object"].get(values["type"])
        if "rest_rpy" not in declared_fields(factory) or "members" in values or "split" in values or "folder" in values:
            continue  # a set: the sets' own table
        rest = "found" if values.get("rest_rpy") is None else \
            "given, (" + ", ".join(f"{float(angle):.4g}" for angle in values["rest_rpy"]) + ")"
        depth = "a fifth of its height" if values.get("approach_depth") is None else _length(values["approach_depth"])
        rows.append(f"| `{option}` | `{values['type']}` | {summary(CONF_DIR / 'object' / f'{option}.yaml')} | "
                    f"{float(values['scale']):g} | {rest} | {depth} |")
    return "\n".join(rows) + "\n"


def stages_table() -> str:
    """Every registered stage, from its declaration: what it does, the settings sections it reads, the files it reads
    (named by a setting, or the run's own) and writes."""
    rows = ["| stage | does | settings | reads | writes (in the run directory) |", "|---|---|---|---|---|"]
    for name in STAGES.in_order():
        stage = stage_named(name)
        settings = ", ".join(f"`{section}`" for section in stage.sections) or "-"
        reads = ", ".join(f"`{read.key}` (null: `{read.file}`)" for read in stage.reads) or \
            (f"`{stage.source.input.key}`" if stage.source is not None else "-")
        writes = ", ".join(f"`{file}`" for file in stage.writes) or "-"
        does = stage.doc if not stage.parts else f"{stage.doc} ({', '.join(stage.parts)})"
        rows.append(f"| `{name}` | {does} | {settings} | {reads} | {writes} |")
    return "\n".join(rows) + "\n"


BLOCKS: dict[str, Callable[[], str]] = {"groups": groups_table, "options": options_table, "registries": registries_table,
                                       "grippers": grippers_table, "objects": objects_table, "stages": stages_table}


def rewrite(text: str) -> str:
    """A page with each generated block's lines replaced by a fresh rendering; an unknown block name is a KeyError."""
    return BLOCK.sub(lambda found: found.group(1) + BLOCKS[found.group("name")](), text)


def reference() -> str:
    defaults = shipped([])
    out = ["# Config keys", "",
           "Generated from the settings' declarations, which Hydra composes `conf/` over as structured-config "
           "schemas, by `python -m graspexp.reference docs/reference/config.md`; a test checks it is current. "
           "Defaults are as `conf/` ships them; `${...}` is an interpolation. Every key below can be set on the "
           "command line as it is, without `+`: `python run.py protocol.hold_duration=1.0`.", ""]
    top = [(name, field) for name, field in declared_fields(Settings).items()
           if name not in OWN and name not in COMPONENTS and not dataclasses.is_dataclass(field.kind)]
    out += ["## Top level", "", *_table([_row(name, field, defaults[name]) for name, field in top])]
    for name, kind in sections().items():
        doc = inspect.getdoc(kind) or ""
        out += [f"## `{name}`", "", doc.split("\n\n")[0].replace("\n", " "), ""]
        if (CONF_DIR / name).is_dir():
            out += ["Options: " + "; ".join(f"`{name}={option}` ({_sets(name, option)})" for option in options(name)),
                    ""]
        out += _table([_row(f"{name}.{key}", sub, defaults[name].get(key, sub.default))
                       for key, sub in declared_fields(kind).items()])
    for group, registry in COMPONENTS.items():
        out += [f"## `{group}`", "", f"Choose one with `{group}=<option>`; each option names a registered `type`'s "
                f"schema (`- /schema/{group}/<type>@_here_` in its defaults) and sets what differs from its defaults.",
                "", *_types(group, registry)]
        for option in options(group):
            values = shipped([f"{group}={option}"])[group]
            factory = registry.get(values["type"])
            fields = {key: f for key, f in declared_fields(factory).items() if key not in registry.runtime}
            out += [f"### `{group}={option}`", "", _first_comment(CONF_DIR / group / f"{option}.yaml"), "",
                    f"`type: {values['type']}`. {_sets(group, option)}", ""]
            out += _table([_row(f"{group}.{key}", f, values.get(key, f.default)) for key, f in fields.items()])
    out += ["## Other groups", ""]
    for group in OTHER_GROUPS:
        out += [f"- `{group}`: " + "; ".join(f"`{option}` ({_first_comment(CONF_DIR / group / f'{option}.yaml')})"
                                             for option in options(group))]
    return "\n".join(out).rstrip() + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m graspexp.reference",
                                     description="Write the config reference, or the guides' generated blocks.")
    what = parser.add_mutually_exclusive_group()
    what.add_argument("output", nargs="?", type=Path,
                      help="the file to write the config reference to (default: standard output)")
    what.add_argument("--pages", action="store_true",
                      help="rewrite the generated blocks of " + ", ".join(PAGES) + " in place")
    arguments = parser.parse_args(argv)
    if arguments.pages:
        for page in PAGES:
            (ROOT / page).write_text(rewrite((ROOT / page).read_text()))
    elif arguments.output is not None:
        arguments.output.write_text(reference())
    else:
        sys.stdout.write(reference())


if __name__ == "__main__":
    main()

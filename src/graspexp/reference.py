"""The config reference, generated from the declarations the schemas are made of (graspexp.config) so it cannot
drift: every key with its type, unit, default (as conf/ ships it) and meaning, every registered component type,
and every option with its parameters and the keys it sets.

    python -m graspexp.reference docs/reference/config.md

A test compares the committed page with a fresh one.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import sys
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from graspexp.config import CONF_DIR, compose
from graspexp.core.registry import Registry
from graspexp.core.settings import Field, allowed_text, declared_fields, describe
from graspexp.stages.settings import COMPONENTS, Settings

OTHER_GROUPS = ("debug", "experiment", "hydra/launcher")


def shipped(overrides: list[str]) -> dict[str, Any]:
    """The composed config as written in conf/ (interpolations kept), without Hydra's own node."""
    values = OmegaConf.to_container(compose(overrides), resolve=False)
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


def _types(group: str, registry: Registry) -> list[str]:
    """The registered types of a group: where each lives, what it is, which options use it."""
    users: dict[str, list[str]] = {}
    for option in options(group):
        users.setdefault(shipped([f"{group}={option}"])[group]["type"], []).append(f"`{option}`")
    rows = ["| type | defined in | what it is | options |", "|---|---|---|---|"]
    for name in registry.names():
        factory = registry.get(name)
        doc = (inspect.getdoc(factory) or "").split("\n\n")[0].replace("\n", " ").replace("|", "\\|")
        rows.append(f"| `{name}` | `{factory.__module__}` | {doc} | {', '.join(users.get(name, [])) or '-'} |")
    return [*rows, ""]


def _first_comment(path: Path) -> str:
    """The comment an option file opens with, as one line (its usage lines left out)."""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        text = line.lstrip("# ").strip()
        if "@package" not in line and not text.startswith("python "):
            lines.append(text)
    return " ".join(lines)


def reference() -> str:
    defaults = shipped([])
    out = ["# Config keys", "",
           "Generated from the settings' declarations, which Hydra composes `conf/` over as structured-config "
           "schemas, by `python -m graspexp.reference docs/reference/config.md`; a test checks it is current. "
           "Defaults are as `conf/` ships them; `${...}` is an interpolation. Every key below can be set on the "
           "command line as it is, without `+`: `python run.py protocol.hold_duration=1.0`.", ""]
    top = [(name, field) for name, field in declared_fields(Settings).items()
           if name != "config" and name not in COMPONENTS and not dataclasses.is_dataclass(field.kind)]
    out += ["## Top level", "", *_table([_row(name, field, defaults[name]) for name, field in top])]
    for name, field in declared_fields(Settings).items():
        if not dataclasses.is_dataclass(field.kind):
            continue
        doc = inspect.getdoc(field.kind) or ""
        out += [f"## `{name}`", "", doc.split("\n\n")[0].replace("\n", " "), ""]
        if (CONF_DIR / name).is_dir():
            out += ["Options: " + "; ".join(f"`{name}={option}` ({_sets(name, option)})" for option in options(name)),
                    ""]
        out += _table([_row(f"{name}.{key}", sub, defaults[name].get(key, sub.default))
                       for key, sub in declared_fields(field.kind).items()])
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


if __name__ == "__main__":
    text = reference()
    if len(sys.argv) > 1:
        Path(sys.argv[1]).write_text(text)
    else:
        sys.stdout.write(text)

"""One source for every key and default: the settings' declarations, which Hydra composes conf/ over.

Every key an option file sets exists in its schema, no option restates a default its schema holds, every key the
config reference lists can be set as it shows, and a wrong-typed value is one line naming the key.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pytest
from omegaconf import OmegaConf

from conftest import CONF, ROOT, compose_config, options
from graspexp.config import check_keys, schema_defaults
from graspexp.core.errors import ConfigError
from graspexp.stages.settings import COMPONENTS, Settings, sections

SECTIONS = sections()


def _own_keys(path: Path) -> dict[str, Any]:
    return {key: value for key, value in OmegaConf.to_container(OmegaConf.load(path), resolve=False).items()
            if key != "defaults"}


def _schema_of(group: str, option: str) -> dict[str, Any]:
    if group in SECTIONS:
        return schema_defaults(SECTIONS[group])
    registry = COMPONENTS[group]
    kind = compose_config([f"{group}={option}"])[group]["type"]
    return {"type": kind, "name": kind, **schema_defaults(registry.get(kind),
                                                                                         registry.runtime)}


OPTIONS = [(group, option) for group in [*COMPONENTS, *(name for name in SECTIONS if (CONF / name).is_dir())]
           for option in options(group)]


@pytest.mark.slow
@pytest.mark.parametrize(("group", "option"), OPTIONS, ids=[f"{g}={o}" for g, o in OPTIONS])
def test_every_key_an_option_sets_is_in_its_schema_and_differs_from_its_default(group: str, option: str) -> None:
    schema = _schema_of(group, option)
    for key, value in _own_keys(CONF / group / f"{option}.yaml").items():
        assert key in schema, f"{group}/{option}.yaml sets {key}, which its schema does not declare"
        assert value != schema[key], f"{group}/{option}.yaml restates the default {group}.{key}={value!r}"


def test_the_primary_config_restates_no_default() -> None:
    top = _own_keys(CONF / "config.yaml")
    for section, values in top.items():
        if section in SECTIONS:
            schema = schema_defaults(SECTIONS[section])
            for key, value in values.items():
                assert key in schema and value != schema[key], f"config.yaml: {section}.{key}={value!r}"


def test_a_key_left_out_takes_its_declared_default() -> None:
    cfg = compose_config([])
    assert cfg.protocol.hold_duration == 3.0 and cfg.sim.solver_iterations == 50  # neither is in any YAML
    assert cfg.gripper.lateral_friction == 1.0 and cfg.object.rolling_friction == 0.0
    settings = Settings.from_config(cfg)
    assert settings.collect.num_grasps == 250 and settings.train.outer_folds == 5


def _reference_keys() -> list[tuple[str | None, str, str]]:
    """(option override or None, key, default as the reference shows it) of every row of the reference."""
    rows, option = [], None
    for line in (ROOT / "docs" / "reference" / "config.md").read_text().splitlines():
        heading = re.match(r"^##+ `([a-z_]+)=([a-z_0-9]+)`", line)
        if heading:
            option = f"{heading.group(1)}={heading.group(2)}"
        elif line.startswith("## "):
            option = None
        row = re.match(r"^\| `([a-z_.0-9]+)` \|[^|]*\|[^|]*\| `?([^`|]*)`? \|", line)
        if row and "." in row.group(1):
            rows.append((option, row.group(1), row.group(2)))
    return rows


def _override_value(shown: str) -> str:
    """A value as the reference shows it (JSON, or a bare string) in Hydra's override grammar."""
    try:
        value = json.loads(shown)
    except json.JSONDecodeError:
        return f"'{shown}'"

    def grammar(item: Any) -> str:
        if isinstance(item, Mapping):
            return "{" + ",".join(f"{key}:{grammar(sub)}" for key, sub in item.items()) + "}"
        if isinstance(item, list):
            return "[" + ",".join(map(grammar, item)) + "]"
        if isinstance(item, str):
            return f"'{item}'"
        return json.dumps(item)

    return grammar(value)


@pytest.mark.slow
def test_every_key_in_the_reference_is_set_as_it_shows_without_plus() -> None:
    by_option: dict[str | None, list[str]] = {}
    for option, key, value in _reference_keys():
        if "${" not in value and value not in ("required", "???"):
            by_option.setdefault(option, []).append(f"{key}={_override_value(value)}")
    assert len(by_option) > 20 and sum(map(len, by_option.values())) > 250
    for option, overrides in by_option.items():
        cfg = compose_config([*([option] if option else []), *overrides])  # Hydra refuses a key it does not know
        absent = object()
        assert all(OmegaConf.select(cfg, override.split("=")[0], default=absent) is not absent
                   for override in overrides)


@pytest.mark.parametrize(("override", "words"), [
    ("protocol.quiescent_hold=maybe", ["protocol.quiescent_hold", "maybe", "true or false"]),
    ("classifier.grid=5", ["classifier.grid", "5", "a mapping"]),
    ("collect.num_grasps=many", ["collect.num_grasps", "many", "an integer"]),
    ("sim.time_step=[1,2]", ["sim.time_step", "[1, 2]", "a number"]),
    ("gripper.tcp_xyz=3", ["gripper.tcp_xyz", "3", "a list of 3 numbers"]),
])
def test_a_wrong_typed_value_is_one_line_naming_the_key(override: str, words: list[str]) -> None:
    with pytest.raises(ConfigError) as raised:
        Settings.from_config(compose_config([override]))
    message = str(raised.value)
    assert "\n" not in message and all(word in message for word in words), message


@pytest.mark.parametrize("arguments", [
    ["gripper.tcp_xyz.0=0.1"],  # an element of a list
    ["classifier.params.max_depth=3"],  # a key of a free-form mapping: Hydra's advice to add it with + is right
    ["gripper=tree", "collect.num_grasps=2"],  # an option that does not exist: Hydra lists the ones that do
    ["object=mesh", "object.scale=0.001"],  # a key beside one still missing (object.mesh=???)
    ["-m", "gripper=two,parallel_jaw", "gripper.finger_mass=0.1"],  # a key only one swept option declares
    ["+collect.anything=1"],
])
def test_what_the_key_check_leaves_to_hydra_or_lets_through(arguments: list[str]) -> None:
    check_keys(arguments, CONF)


@pytest.mark.parametrize(("arguments", "words"), [
    (["collect.num_grasp=10"], ["collect.num_grasp=10", "did you mean collect.num_grasps"]),
    (["stge=train"], ["stge", "did you mean stage"]),
    (["-m", "collect.num_grasp=1,2"], ["collect.num_grasp='1,2'"]),
    (["object=mesh", "object.mesh_file=a.stl"], ["object.mesh_file", "did you mean object.mesh"]),
])
def test_an_undeclared_key_names_the_closest(arguments: list[str], words: list[str]) -> None:
    with pytest.raises(ConfigError) as raised:
        check_keys(arguments, CONF)
    assert all(word in str(raised.value) for word in words), str(raised.value)

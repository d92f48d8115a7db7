"""What a job's MLflow run is called and tagged with: its components' names, stage and place in a sweep, and
the overrides its sweep varies.

`names` maps each of NAMED to its name: a job's built components' (graspexp.stages.scene), or for a sweep's job
that never got as far as building them (its config did not validate) what its composed config says.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

NAMED = ("gripper", "object", "sampler", "classifier")  # the config groups a run's name is made of
TAGGED = (*NAMED, "features", "camera", "scene")  # and the groups its tags name: what a study of held-out objects
# or of tables varies
# A job's varied overrides are also logged as params `Sweep.<key>`: MLflow's compare view lists params in code-point
# order, so upper case puts them before every config key, first in the table and in its parallel-coordinates plot.
SWEPT_PARAMS = "Sweep"


@dataclass(frozen=True)
class SweepJob:
    """One job of a multirun: its number, its overrides, its sweep's parent run (None if untracked) and `varied`:
    the (key, value) of its overrides that the sweep varies across its jobs."""

    number: int
    overrides: tuple[str, ...]
    parent_run_id: str | None
    varied: tuple[tuple[str, str], ...] = ()

    def tags(self) -> dict[str, str]:
        return {"sweep.job": str(self.number), "sweep.overrides": " ".join(self.overrides),
                "sweep.varied": " ".join(f"{key}={value}" for key, value in self.varied)}


def sampler_name(sampler: Mapping[str, Any]) -> str:
    """A sampler option's name, or for a config written before samplers had one, its type."""
    return str(sampler.get("name", sampler["type"]))


def configured_names(config: Mapping[str, Any]) -> dict[str, str]:
    """The names a composed config gives its components, for a job whose components were never built."""
    return {"gripper": str(config["gripper"]["name"]), "object": str(config["object"]["name"]),
            "sampler": sampler_name(config["sampler"]),
            "classifier": str(config["classifier"].get("name", config["classifier"]["type"])),
            **{group: _option(config.get(group)) for group in ("features", "camera", "scene")}}


def _option(section: Any) -> str:
    """A component section's name (its option's), its type for one written before components had names, or n/a."""
    if not isinstance(section, Mapping):
        return "n/a"
    source = section.get("source")  # a geometry feature set's cloud (and its occlusion cues): their words in the tag
    words = ", ".join([str(source), *(["occlusion"] if section.get("occlusion") else [])]) if source else ""
    name = str(section.get("name", section.get("type", "n/a")))
    return f"{name} ({words})" if words else name


def run_name(names: Mapping[str, str], sweep: SweepJob | None = None) -> str:
    """gripper-object-sampler-classifier, and in a sweep the other overrides it varies (the UI's charts and
    tables label runs by name: jobs of a hyperparameter sweep would otherwise look the same)."""
    name = "-".join(str(names[key]) for key in NAMED)
    rest = [f"{key}={value}" for key, value in (sweep.varied if sweep else ()) if key not in NAMED]
    return " ".join([name, *rest])


def run_tags(names: Mapping[str, str], stage: str, sweep: SweepJob | None = None) -> dict[str, str]:
    """The job's components' names (feature set and camera too) and stage, and in a sweep its job number and
    overrides."""
    return {**{key: str(names[key]) for key in TAGGED if key in names}, "stage": str(stage),
            **(sweep.tags() if sweep else {})}

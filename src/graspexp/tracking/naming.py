"""What a job's MLflow run is called and tagged with: its component choices, stage and place in a sweep, and
the overrides its sweep varies.

Read from the composed config as a plain mapping, so a sweep can name a job that never got as far as
building its settings (one whose config did not validate).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


NAMED = ("gripper", "object", "sampler", "classifier")  # the config groups a run's name is made of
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


def run_name(config: Mapping[str, Any], sweep: SweepJob | None = None) -> str:
    """gripper-object-sampler-classifier, and in a sweep the other overrides it varies (the UI's charts and
    tables label runs by name: jobs of a hyperparameter sweep would otherwise look the same)."""
    name = f"{config['gripper']['name']}-{config['object']['name']}-{config['sampler']['type']}-" \
           f"{config['classifier']['type']}"
    rest = [f"{key}={value}" for key, value in (sweep.varied if sweep else ()) if key not in NAMED]
    return " ".join([name, *rest])


def run_tags(config: Mapping[str, Any], sweep: SweepJob | None = None) -> dict[str, str]:
    """The job's choices and stage, and in a sweep its job number and overrides."""
    return {"gripper": str(config["gripper"]["name"]), "object": str(config["object"]["name"]),
            "sampler": str(config["sampler"]["type"]), "classifier": str(config["classifier"]["type"]),
            "stage": str(config["stage"]), **(sweep.tags() if sweep else {})}

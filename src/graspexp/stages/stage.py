"""What a stage declares of itself, and the registry of stages: `stage=<name>` runs one, or a sequence of them.

A stage states its name and what it does, the settings sections it reads (dataclasses, the schema of each), the
files it reads (each named by a setting, or the run's own when an earlier stage of the job writes it) and writes, its
own checks, whether it takes the scene of the file it reads, whether it needs one object, and whether the job's MLflow
run is open around it. The job (graspexp.stages) and its checks (graspexp.stages.checks) read these declarations;
they keep no table of stages. A new stage is one module that registers its Stage here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from graspexp.core.background import Background
from graspexp.core.registry import Registry

# What a stage is handed, named here by what it is: this module sits beneath the job and its scene, which read it.
Job = Any  # graspexp.stages.job.Job
Scene = Any  # graspexp.stages.scene.Scene


@dataclass(frozen=True)
class Input:
    """A file a stage reads: named by the setting `key` (null: the run's own `file`, which an earlier stage of the
    job writes or the run folder holds), checked by `load(value)` (a ConfigError unless it is such a file), unless
    `loaded_later(value)` says it is only reachable once the job's run is open (an MLflow model URI)."""

    key: str
    file: str
    load: Callable[[str], Any]
    what: str  # "a dataset", "a model": for messages
    loaded_later: Callable[[str], bool] = lambda value: False
    example: str = ""  # other values it takes, for the hint: "models:/<model id>"


@dataclass(frozen=True)
class Source:
    """The input whose scene the stage takes when it runs alone: the scene its file carries (`scene(value)`; None
    for a file that carries none) replaces the configured one where the command line does not set it. `allowed`, a
    settings key (`evaluate.other_scene`) that lets the command line set another on purpose; `seed`: the seed too (a
    replayed grasp is drawn from its file's); `novel`: for a model that may be evaluated on objects it never saw,
    the objects it was trained on ([] where it does not say), else None."""

    input: Input
    scene: Callable[[str], Mapping[str, Any] | None]
    allowed: str | None = None
    seed: bool = False
    novel: Callable[[str], list[str] | None] | None = None  # a model's objects, if it may be asked of others


Check = Callable[[Scene, Path, Sequence[str]], None]  # (the job's scene, its run folder, the stages it runs)


@dataclass(frozen=True)
class Stage:
    """One stage, or (`parts`) a sequence of stages one job runs in order. `sections`: the settings sections it
    declares, by name; `reads` and `writes`: its files; `check`: what its settings' types and bounds cannot say,
    raised as a ConfigError before anything runs; `simulates`: the scene whose objects it simulates (prepared by the
    checks); `one_object`: it reads one object, not a set; `scene`: it runs in a scene (a report compares runs and has
    none); `opens_run`: the job's MLflow run is open around it; `ahead`: work of it that needs nothing from the stage
    before it, started in the background as that one starts, or as the job's MLflow run opens for the first stage
    (None from it: not worth it here); the stage takes it from `job.ahead`."""

    name: str
    doc: str
    run: Callable[[Job], None] | None = None
    parts: tuple[str, ...] = ()
    sections: Mapping[str, type] = field(default_factory=dict)
    reads: tuple[Input, ...] = ()
    writes: tuple[str, ...] = ()
    check: Check | None = None
    source: Source | None = None
    simulates: Callable[[Scene], Scene] | None = None
    one_object: bool = False
    scene: bool = True
    opens_run: bool = True
    ahead: Callable[[Job], Background[Any] | None] | None = None


STAGES = Registry("stage", ["graspexp.stages"], key="stage")
STAGES.register("all")(Stage("all", "the whole run, in one job", parts=("collect", "train", "evaluate")))


def stage_named(name: str) -> Stage:
    return STAGES.get(name)


def sequence(name: str) -> tuple[Stage, ...]:
    """The stages `stage=name` runs, in order."""
    stage = stage_named(name)
    return tuple(stage_named(part) for part in stage.parts) if stage.parts else (stage,)


def stage_sections() -> dict[str, type]:
    """Every registered stage's settings sections, by name, in the order the stages are registered."""
    found: dict[str, type] = {}
    for name in STAGES.in_order():
        found.update(stage_named(name).sections)
    return found

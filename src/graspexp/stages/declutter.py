"""The declutter stage: the benchmark VGN and GIGA report. Rounds of a table of objects (scene=pile or packed) are
cleared grasp by grasp by each planner (graspexp.sim.declutter): a geometry model ranking the sampler's candidates
on the camera's view, the sampler's random candidate, and a top-down grasp at the highest point seen. Every planner
meets the same tables. Per planner: grasp success rate (GSR, over the grasps tried) and percent cleared (DR, over the
objects placed; one pushed off the workspace is not cleared), and a per-round table.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pandas as pd

from graspexp.core.errors import ConfigError
from graspexp.core.files import atomic_write
from graspexp.core.geometry import rotation_matrices
from graspexp.core.settings import Spec
from graspexp.dataset import GraspOutcome
from graspexp.execution.driver import Part, run_parts
from graspexp.learn.geometry import score_grasps, surface_step
from graspexp.learn.models import load_model, model_scene
from graspexp.sim.camera import Observation
from graspexp.sim.clutter import Attempt, ClutterWorld
from graspexp.sim.declutter import (
    DECLUTTER_STREAM,
    NO_GRASP,
    HighestPoint,
    Planner,
    RandomCandidate,
    Rounds,
    RoundsSpec,
    round_task,
)
from graspexp.sim.grippers.hand import HandGeometry
from graspexp.sim.objects.library import library_of
from graspexp.sim.pictures import Picture, save_film, save_picture_grid
from graspexp.sim.registries import OBJECTS
from graspexp.sim.samplers import GraspCandidate
from graspexp.sim.tables import Draw, tcp_of
from graspexp.stages.job import Job
from graspexp.stages.pictures import check_replayed, drawn_view
from graspexp.stages.scene import Scene
from graspexp.stages.stage import STAGES, Stage
from graspexp.stages.tables import check_tables, table_fields

log = logging.getLogger("graspexp")

PLANNERS = ("model", "random", "highest")
MODEL_FILE = "model.skops"
PICTURED = 4  # rounds whose first grasp declutter_first_grasps.png shows
FILM_FPS = 2.0  # frames a second of declutter_round.gif: each a moment of a grasp


@dataclass(frozen=True)
class DeclutterSettings:
    """The declutter benchmark: how many rounds, which planners, how many candidates each view gives them."""

    rounds: Annotated[int, Spec("tables cleared per planner (VGN and GIGA report 100)", ge=1)] = 100
    planners: Annotated[tuple[str, ...], Spec("who picks each grasp: model (declutter.model ranks the candidates), "
                                              "random (the sampler's first candidate), highest (top-down at the "
                                              "highest point seen)", allowed=f"a list of {', '.join(PLANNERS)}")] = \
        PLANNERS
    candidates: Annotated[int, Spec("candidates the sampler draws on each view for the model to rank (64: the lever "
                                    "that carried the pile tables, docs/results.md)", ge=1)] = 64
    max_failures: Annotated[int, Spec("failed grasps in a row that end a round", ge=1)] = 2
    model: Annotated[str | None, Spec("a geometry model.skops of the job's gripper; null: this run's own (stage="
                                      "clutter trains it first)", allowed="a model file path, or null")] = None
    objects: Annotated[dict[str, Any] | None, Spec("an object set's keys the tables change, e.g. {split: test}: "
                                                   "tables of objects the model never saw (null: the job's objects)",
                                                   allowed="a mapping of the object set's keys, or null")] = None


@lru_cache(maxsize=4)
def _loaded(path: str) -> Any:
    return load_model(path)


@dataclass(frozen=True)
class ModelPlanner:
    """The candidate a geometry model scores highest, its features read from the view's cloud of the whole table (the
    neighbours in the hand's way are in them). `digest` names the model file's bytes: rounds of another model are
    other rounds."""

    model: str
    digest: str
    name: str = "model"

    def plan(self, view: Observation, draw: Draw, hand: HandGeometry, count: int) \
            -> tuple[GraspCandidate, float] | None:
        drawn = draw(count)
        if not drawn:
            return None
        scores = score_grasps(_loaded(self.model), np.stack([tcp_of(c) for c in drawn]), view.points, view.normals,
                             viewpoint=view.eyes)
        best = int(np.argmax(scores))
        return drawn[best], float(scores[best])


def _tables(scene: Scene) -> dict[str, Any]:
    """The object set the tables draw from: the job's, with declutter.objects' keys changed."""
    settings = scene.settings
    chosen = {**settings.object, **(settings.declutter.objects or {})}
    try:
        OBJECTS.check(chosen)
        library_of(chosen)
    except ConfigError as error:
        raise error.moved("object.", "declutter.objects.") from None
    return chosen


def _model_path(run_dir: Path, settings: Any) -> Path:
    """The model file the model planner reads: declutter.model, else the run's own."""
    return Path(settings.declutter.model).expanduser().resolve() if settings.declutter.model else \
        (run_dir / MODEL_FILE).resolve()


def planner_named(name: str, model: Path) -> Planner:
    """The planner `name` of declutter.planners; the model planner reads `model`."""
    if name == "random":
        return RandomCandidate()
    if name == "highest":
        return HighestPoint()
    return ModelPlanner(str(model), hashlib.sha256(model.read_bytes()).hexdigest()[:16])


def rounds_spec(scene: Scene, planner: Planner) -> RoundsSpec:
    d = scene.settings.declutter
    return RoundsSpec(**table_fields(scene, _tables(scene)), planner=planner, candidates=d.candidates,
                      max_failures=d.max_failures)


def declutter(job: Job) -> None:
    d = job.settings.declutter
    model = _model_path(job.run_dir, job.settings)
    specs = [rounds_spec(job.scene, planner_named(name, model)) for name in d.planners]
    rounds = list(range(d.rounds))
    stores = [job.chunk_store(f"declutter_{spec.planner.name}", DECLUTTER_STREAM, spec) for spec in specs]
    job.resume("declutter", stores)
    parts = [Part(spec, rounds, store) for spec, store in zip(specs, stores)]
    frames = run_parts(parts, round_task, job.executor, job.settings.collect.progress, unit=("round", "planner"))
    attempts = pd.concat(frames, ignore_index=True)
    table = round_table(attempts)
    found = {f"{planner}_{key}": value for planner, rows in attempts.groupby("planner", sort=False)
             for key, value in round_figures(rows).items()}
    paths = [_written(attempts, job.run_dir / "declutter.csv"), _written(table, job.run_dir / "rounds.csv")]
    job.log_metrics("declutter", found)
    job.log_artifacts(*paths)
    job.log_artifacts(*save_pictures(job, specs[0], attempts))
    for planner in d.planners:
        log.info("declutter, %s: GSR %.3f, DR %.3f (%d grasps, %d of %d objects cleared, %d rounds)", planner,
                 found[f"{planner}_gsr"], found[f"{planner}_dr"], found[f"{planner}_grasps"],
                 found[f"{planner}_cleared"], found[f"{planner}_objects"], found[f"{planner}_rounds"])


class _Enough(Exception):
    """Ends a round being pictured once its first grasp is."""


class _Recorder:
    """Pictures of a round's grasps as it runs (a Watch): per grasp its depth view, its cloud with the grasp drawn,
    the table at each phase of the trial and after it; with `first_only`, the round ends after its first grasp."""

    def __init__(self, camera: Any, hand: HandGeometry, size: tuple[int, int], first_only: bool) -> None:
        self.camera, self.hand, self.size, self.first_only = camera, hand, size, first_only
        self.grasps: list[dict[str, Any]] = []

    def seen(self, attempt: int, view: Observation, candidate: GraspCandidate, score: float) -> None:
        tcp = tcp_of(candidate)
        axes = rotation_matrices(np.asarray([tcp[3:]]))[0]
        closing = axes @ np.asarray(self.hand.closing_axis or (1.0, 0.0, 0.0))
        depth, cloud = drawn_view(self.camera, view, tcp[:3], closing, axes[:, 2], self.hand, self.size)
        self.grasps.append({"attempt": attempt, "depth": depth, "cloud": cloud, "phases": {}, "score": score})

    def phase(self, attempt: int, name: str, world: ClutterWorld) -> None:
        self.grasps[-1]["phases"][name] = world.picture(self.size[1], self.size[0])

    def done(self, attempt: int, world: ClutterWorld, outcome: Attempt) -> None:
        self.grasps[-1].update(after=world.picture(self.size[1], self.size[0]), target=outcome.target,
                               outcome=outcome.result.outcome.value, lifted=len(outcome.lifted))
        if self.first_only:
            raise _Enough


def _recorded(rounds: Rounds, round_id: int, recorder: _Recorder) -> list[dict[str, Any]]:
    try:
        rounds.run_round(round_id, recorder)
    except _Enough:
        pass
    return recorder.grasps


def save_pictures(job: Job, spec: RoundsSpec, attempts: pd.DataFrame) -> list[Path]:
    """declutter_first_grasps.png (the first grasp of the first PICTURED rounds: the depth view, the cloud with the
    grasp, the hand closed and holding, the table after) and declutter_round.gif (round 0, every grasp), both of the
    planner of `spec`, each grasp executed again and checked against its row."""
    render = job.settings.render
    if not render.enabled:
        return []
    rounds, size = spec.simulator(), (render.height, render.width)
    hand = rounds.hand.geometry
    film = _recorded(rounds, 0, _Recorder(rounds.camera, hand, size, first_only=False))  # its first grasp pictured too
    checks = [(0, grasp) for grasp in film] + [
        (round_id, grasp) for round_id in range(1, min(PICTURED, job.settings.declutter.rounds))
        for grasp in _recorded(rounds, round_id, _Recorder(rounds.camera, hand, size, first_only=True))]
    rows = [(f"round {round_id}: {grasp['target']}", [
        Picture(grasp["depth"], "depth view"), Picture(grasp["cloud"], "cloud, grasp picked"),
        Picture(grasp["phases"].get("close"), "closed"), Picture(grasp["phases"].get("hold"), "held"),
        Picture(grasp["after"], f"{grasp['outcome']}: the table after")]) for round_id, grasp in checks
        if grasp["attempt"] == 0]
    paths = [save_picture_grid(rows, f"{job.name}: the first grasp of {len(rows)} rounds, planner "
                               f"{spec.planner.name}", job.run_dir / "declutter_first_grasps.png")] if rows else []
    frames, captions = [], []
    for grasp in film:
        shown = [("view", grasp["depth"]), ("grasp picked", grasp["cloud"]), *grasp["phases"].items(),
                 (f"{grasp['outcome']}, after", grasp["after"])]
        for what, image in shown:
            frames.append(_framed(image, size))
            captions.append(f"round 0, grasp {grasp['attempt'] + 1}: {what}")
    if frames:
        paths.append(save_film(frames, captions, FILM_FPS, job.run_dir / "declutter_round.gif"))
    for round_id, grasp in checks:
        stored = attempts[(attempts["planner"] == spec.planner.name) & (attempts["grasp_id"] == round_id) &
                          (attempts["attempt"] == grasp["attempt"])]
        check_replayed(stored.iloc[0], {**grasp, "grasp_id": round_id}, f"declutter round {round_id}")
    return paths


def _framed(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """`image` centred on a white frame of `size` (h, w): a film's frames are all one size."""
    frame = np.full((*size, 3), 255, np.uint8)
    top, left = (size[0] - image.shape[0]) // 2, (size[1] - image.shape[1]) // 2
    frame[top:top + image.shape[0], left:left + image.shape[1]] = image
    return frame


def _written(frame: pd.DataFrame, path: Path) -> Path:
    return atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False))


def round_figures(rows: pd.DataFrame) -> dict[str, float]:
    """GSR (successful grasps over grasps tried) and DR (objects lifted off the table over objects placed) of one
    planner's rows, with the counts they come from; rounds that could not be run are left out."""
    ran = rows[rows["outcome"] != GraspOutcome.FAILED.value]
    tried = ran[ran["outcome"] != NO_GRASP]
    success = tried["success"].astype(bool)
    placed = float(ran.groupby("grasp_id")["placed"].first().sum())
    cleared = float(tried.loc[success, "lifted_count"].sum())
    return {"rounds": float(ran["grasp_id"].nunique()), "objects": placed, "grasps": float(len(tried)),
            "successes": float(success.sum()), "cleared": cleared,
            "gsr": float(success.mean()) if len(tried) else float("nan"),
            "dr": cleared / placed if placed else float("nan"),
            "pushed_out": float(ran["pushed_out"].sum()), "two_lifted": float((tried["lifted_count"] > 1).sum())}


def round_table(attempts: pd.DataFrame) -> pd.DataFrame:
    """One row per planner and round: its objects, grasps, successes, objects cleared, GSR and DR, how it ended."""
    rows = []
    for (planner, round_id), group in attempts.groupby(["planner", "grasp_id"], sort=False):
        found = round_figures(group)
        rows.append({"planner": planner, "round": int(round_id), "placed": found["objects"],
                     "grasps": found["grasps"], "successes": found["successes"], "cleared": found["cleared"],
                     "gsr": found["gsr"], "dr": found["dr"], "pushed_out": found["pushed_out"],
                     "ended": group["ended"].iloc[0] if "ended" in group else "not run"})
    return pd.DataFrame(rows)


def check(scene: Scene, run_dir: Path, stages: Sequence[str]) -> None:
    """A table of objects, seen by a camera, a view sampler, a set large enough, and the model the planners read."""
    s = scene.settings
    check_tables(scene, "stage=declutter", len(library_of(_tables(scene))), "widen declutter.objects")
    unknown = [name for name in s.declutter.planners if name not in PLANNERS]
    if unknown or not s.declutter.planners:
        raise ConfigError("declutter.planners", list(s.declutter.planners), f"a list of {', '.join(PLANNERS)}")
    if "model" in s.declutter.planners:
        _check_model(scene, _model_path(run_dir, s), "train" in stages)


def _check_model(scene: Scene, path: Path, trained_first: bool) -> None:
    """The model the `model` planner reads: a geometry model of the job's gripper (unless the job trains it)."""
    s = scene.settings
    if trained_first and not s.declutter.model:
        if s.features["type"] != "geometry":
            raise ConfigError("features", s.features.get("name", s.features["type"]), "features=geometry for "
                              "stage=clutter: the model ranks candidates from the table's cloud")
        return
    if not path.is_file():
        raise ConfigError("declutter.model", s.declutter.model, "a model.skops for the model planner",
                          "e.g. declutter.model=outputs/runs/<run>/model.skops, or leave model out of "
                          "declutter.planners")
    model = load_model(path)
    if surface_step(model) is None:
        raise ConfigError("declutter.model", str(path), "a geometry model (features=geometry): it ranks "
                          "candidates from the table's cloud")
    recorded = (model_scene(model) or {}).get("gripper", {})
    if recorded.get("name") not in (None, scene.names["gripper"]):
        raise ConfigError("declutter.model", str(path), f"a model of gripper={scene.names['gripper']} (it is of "
                          f"gripper={recorded.get('name')})", "run with the model's gripper, or another model")


STAGE = STAGES.register("declutter")(Stage(
    "declutter", "clears tables of objects (scene=pile or packed) grasp by grasp with each planner: GSR, DR and a "
    "table per round", declutter, sections={"declutter": DeclutterSettings},
    writes=("declutter.csv", "rounds.csv", "declutter_first_grasps.png", "declutter_round.gif",
            "chunks/declutter_<planner>/"), check=check))
STAGES.register("clutter")(Stage("clutter", "collects and trains a geometry model on single objects, then runs the "
                                 "declutter benchmark with it", parts=("collect", "train", "declutter")))

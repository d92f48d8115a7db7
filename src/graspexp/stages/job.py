"""The job: what the stages of one run share (its scene, folder, MLflow run and results so far), and how a stage
simulates grasps of its objects, now or in the background."""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property, partial
from pathlib import Path
from typing import Any, TypeVar

import pandas as pd

from graspexp.core.background import Background
from graspexp.core.files import atomic_write
from graspexp.dataset import MODEL_INPUT_COLUMNS, load_dataset
from graspexp.execution.chunks import ChunkStore, find_resumable, fingerprint
from graspexp.execution.driver import Part, run_parts
from graspexp.execution.executors import Executor
from graspexp.execution.worker import collect_task
from graspexp.sim.samplers import NoCandidate
from graspexp.sim.simulator import SceneSpec, Simulator
from graspexp.stages.scene import Scene
from graspexp.stages.settings import Settings
from graspexp.tracking.naming import SWEPT_PARAMS, SweepJob, run_name, run_tags
from graspexp.tracking.report import HEADLINE, HEADLINE_SECTION
from graspexp.tracking.tracker import Tracker

log = logging.getLogger("graspexp")
T = TypeVar("T")


@dataclass
class Job:
    """One run of one or more stages into `run_dir`; in a multirun, `sweep` places it under the sweep's parent."""

    scene: Scene
    run_dir: Path
    sweep: SweepJob | None = None
    metrics: dict[str, float] = field(default_factory=dict)
    dataset: pd.DataFrame | None = None
    model: Any = None
    baseline: Any = None  # a geometry model's pose-only baseline, trained beside it
    ahead: dict[str, Background[Any]] = field(default_factory=dict)  # by stage: its work started early (Stage)

    @cached_property
    def tracker(self) -> Tracker:
        return Tracker.from_settings(self.settings.tracking)

    @property
    def settings(self) -> Settings:
        return self.scene.settings

    @property
    def spec(self) -> SceneSpec:
        return self.scene.spec

    @property
    def executor(self) -> Executor:
        return self.scene.executor

    @property
    def rest_rpy(self) -> tuple[float, float, float]:
        return self.scene.rest_rpy

    @property
    def name(self) -> str:
        return run_name(self.scene.names, self.sweep)

    @contextmanager
    def tracked(self, opens_run: bool = True) -> Iterator[None]:
        """The job's MLflow run around its stages (a child of the sweep's parent in a multirun); FAILED if a
        stage raises. Its metrics.json, Hydra config and log are logged as it closes."""
        if not opens_run:
            yield
            return
        parent = self.sweep.parent_run_id if self.sweep else None
        params = {**self.settings.config, **({SWEPT_PARAMS: dict(self.sweep.varied)} if self.sweep else {})}
        tags = run_tags(self.scene.names, self.settings.stage, self.sweep)
        with self.tracker.start(self.name, tags, params, parent):
            yield
            for artifact in ("metrics.json", ".hydra", "run.log"):
                self.tracker.log_artifact(self.run_dir / artifact, "hydra" if artifact == ".hydra" else None)

    def log_metrics(self, stage: str, found: dict[str, float]) -> None:
        """Log `found` as `stage/name`, the HEADLINE ones also as `Headline/stage_name`: the first section of
        MLflow's chart view (graspexp.tracking.report). metrics.json holds `stage/name` only."""
        headline = {f"{stage}_{name}": value for name, value in found.items() if f"{stage}/{name}" in HEADLINE}
        if headline:  # first: MLflow's compare view plots a run's first logged metric
            self.tracker.log_metrics(HEADLINE_SECTION, headline)
        self.metrics.update(self.tracker.log_metrics(stage, found))

    def log_artifacts(self, *paths: Path, folder: str | None = None) -> None:
        for path in paths:
            self.tracker.log_artifact(path, folder)

    def write_metrics(self) -> None:
        text = json.dumps(self.metrics, indent=2, sort_keys=True)
        atomic_write(self.run_dir / "metrics.json", lambda tmp: tmp.write_text(text))

    def chunk_store(self, name: str, stream: int, spec: SceneSpec | None = None) -> ChunkStore:
        return ChunkStore(self.run_dir / "chunks" / name, fingerprint(spec or self.spec, f"{name}:{stream}"))

    def member_stores(self, name: str, stream: int, scene: Scene | None = None) -> list[tuple[Scene, ChunkStore]]:
        """Each object's scene (the job's, or `scene`'s) and resumed store, named as its library names it."""
        scene = scene or self.scene
        members = [(member, self.chunk_store(scene.library.store_name(name, member.object.name), stream, member.spec))
                   for member in scene.members]
        self.resume(name, [store for _, store in members])
        return members

    def resumed_store(self, name: str, stream: int, spec: SceneSpec | None = None) -> ChunkStore:
        """This job's chunk store for `name`, resumed (`resume`)."""
        store = self.chunk_store(name, stream, spec)
        self.resume(name, [store])
        return store

    def resume(self, stage: str, stores: list[ChunkStore]) -> None:
        """With `collect.resume`, each store takes the finished chunks of an earlier run with the same scene (the
        latest under outputs/, or in the run directory given), so only the missing grasps are simulated; one log line
        for the stage's stores. Evaluation's fresh grasps resume the same way: comparing classifiers on one dataset
        then simulates its fresh grasps once."""
        resume, paths = self.settings.collect.resume, self.settings.paths
        if not resume:
            return
        adopted, found, sources = 0, 0, set()
        for store in stores:
            earlier = Path(str(resume)) / "chunks" / store.folder.name if resume is not True else \
                find_resumable([Path(paths.runs), Path(paths.multirun)], store)
            if earlier is not None and earlier.is_dir() and earlier.resolve() != store.folder.resolve():
                adopted, found = adopted + store.adopt(earlier), found + 1
                sources.add(earlier.parent.parent)
        if not sources:
            log.warning("resume: no earlier %s chunks with this config under %s", stage, paths.outputs)
            return
        objects = f" of {found} of {len(stores)} objects" if len(stores) > 1 else ""
        where = next(iter(sources)) if len(sources) == 1 else f"{len(sources)} earlier runs"
        log.info("resume: %d finished %s chunks%s taken from %s", adopted, stage, objects, where)

    def simulated(self, members: list[tuple[Scene, ChunkStore]], stream: int, ids: list[int],
                  stop: threading.Event | None = None) -> list[pd.DataFrame]:
        """The rows of grasp ids `ids` of `stream` on each member, each from its store: simulated on the job's
        executor as their chunks are missing (`stop`: in the background, with no progress bar)."""
        parts = [Part(member.spec, ids, store, member.simulator) for member, store in members]
        return run_parts(parts, partial(collect_task, stream=stream), self.executor,
                         self.settings.collect.progress and stop is None, stop=stop)

    def in_background(self, work: Callable[[threading.Event], T], name: str) -> Background[T] | None:
        """`work` started in a background thread while this process goes on, if the executor's trials run in worker
        processes of their own (None: they would run in this process, beside nothing)."""
        return Background(work, name) if self.executor.beside else None

    def ahead_or(self, stage: str, now: Callable[[], T], waiting: str | None = None) -> T:
        """What `stage`'s ahead work returned (logging `waiting` if it is still running), else `now()`. The work stays
        in `ahead` until it is in, so an interrupt while the stage waits for it stops it; then it is gone, and
        nothing of it runs beside later stages."""
        work = self.ahead.get(stage)
        if work is None:
            return now()
        if waiting is not None and work.running:
            log.info("waiting for %s", waiting)
        value = work.result()
        del self.ahead[stage]
        return value

    def dataset_from(self, source: str | None, key: str) -> pd.DataFrame:
        """The dataset named by `source`, else this job's own (in memory or in its run directory)."""
        if source is not None:
            return load_dataset(source, key)
        return self.dataset if self.dataset is not None else load_dataset(self.run_dir / "dataset.parquet", key)


def expected_poses(simulator: Simulator, stream: int, ids: list[int]) -> pd.DataFrame:
    """The pose columns the trials of `ids` are expected to record, found without simulating them (none for an id
    its sampler finds no candidate for: no trial of it runs)."""
    rows = []
    for grasp_id in ids:
        try:
            rows.append(simulator.expected_row(stream, grasp_id))
        except NoCandidate:
            continue
    return pd.DataFrame(rows, columns=["grasp_id", *MODEL_INPUT_COLUMNS])

"""The collect stage: simulate the dataset's grasps (at random, or in active rounds) and write it."""

from __future__ import annotations

import logging
import shutil
import threading
from collections.abc import Callable
from functools import partial
from pathlib import Path

import pandas as pd

from graspexp.core.background import Background
from graspexp.core.errors import ConfigError
from graspexp.dataset import GraspOutcome, load_dataset, write_dataset
from graspexp.learn.active import ChoosingModel, collect_actively
from graspexp.learn.coverage import coverage
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.execution.driver import Part, run_parts, simulate_grasps
from graspexp.sim.simulator import COLLECT_STREAM
from graspexp.execution.worker import collect_task
from graspexp.stages.job import Job, Stage, expected_poses
from graspexp.stages.surfaces import write_surfaces

log = logging.getLogger("graspexp")


def collect(job: Job) -> None:
    settings = job.settings.collect
    write_surfaces(job.scene.members, job.run_dir)  # what a geometry model reads of each object
    if settings.sampling == "active":
        store = job.resumed_store("collect", COLLECT_STREAM)
        df = _collect_actively(job, partial(simulate_grasps, job.spec, stream=COLLECT_STREAM, store=store,
                                            executor=job.executor, progress=settings.progress))
    else:
        df = pd.concat(job.ahead_or(NAME, partial(_simulated, job)), ignore_index=True)
    path = write_dataset(df, job.run_dir, scene=job.scene.record)
    found = {"grasps": len(df), "success_rate": float(df["success"].mean())}
    found.update({f"outcome_{o.value}": float((df["outcome"] == o.value).mean()) for o in GraspOutcome})
    found["unstable_rate"] = found["outcome_unstable"]
    if job.spec.robustness.count:
        found["robustness_mean"] = float(df["robustness"].mean())
    if settings.coverage_reference is not None:
        reference = reference_grasps(settings.coverage_reference, str(df["gripper"].iloc[0]), str(df["object"].iloc[0]))
        found["coverage"] = coverage(df, reference)
    found.update(job.executor.metrics())  # its workers and nodes, grasps per second, peak memory per worker
    job.log_metrics("collect", found)
    job.log_artifacts(path, path.with_suffix(".csv"), folder="dataset")
    generated = job.scene.gripper.generated  # a hand made from dimensions: keep its URDF
    if generated is not None:
        job.log_artifacts(Path(shutil.copyfile(generated, job.run_dir / "gripper.urdf")))
    log.info("collected %d grasps, success rate %.3f -> %s", len(df), found["success_rate"], path)
    job.dataset = df


REFERENCE_KEY = "collect.coverage_reference"


def reference_grasps(source: str, gripper: str | None = None, obj: str | None = None) -> pd.DataFrame:
    """The grasps of a dataset file, or of every dataset.parquet under a folder (a sweep's, several samplers'
    runs); with `gripper` and `obj`, only theirs."""
    path = Path(source)
    files = sorted(path.rglob("dataset.parquet")) if path.is_dir() else [path]
    if not files:
        raise ConfigError(REFERENCE_KEY, source, "a dataset file, or a folder holding dataset.parquet files")
    rows = pd.concat([load_dataset(file, REFERENCE_KEY) for file in files], ignore_index=True)
    if gripper is not None and {"gripper", "object"} <= set(rows.columns):
        rows = rows[(rows["gripper"] == gripper) & (rows["object"] == obj)]
    return rows


def _collect_actively(job: Job, simulate: Callable[[list[int]], pd.DataFrame]) -> pd.DataFrame:
    """collect.sampling=active: rounds that simulate the candidates the job's classifier is least sure of."""
    s = job.settings
    tunable = CLASSIFIERS.build(s.classifier, features=FEATURES.build(s.features, rest_rpy=job.rest_rpy,
                                                                 hand=job.scene.gripper.geometry), seed=s.seed)
    with job.scene.simulator() as simulator:  # one scene scores every round's pool
        return collect_actively(s.active, s.collect.num_grasps, simulate,
                                partial(expected_poses, simulator, COLLECT_STREAM),
                                ChoosingModel(tunable, s.train, s.seed))


def _simulated(job: Job, stop: threading.Event | None = None) -> list[pd.DataFrame]:
    """collect.num_grasps random grasps per object: a set's members are simulated as runs of each alone would be."""
    settings = job.settings.collect
    ids = list(range(settings.num_grasps))
    parts = [Part(scene.spec, ids, store) for scene, store in job.member_stores("collect", COLLECT_STREAM)]
    return run_parts(parts, partial(collect_task, stream=COLLECT_STREAM), job.executor, settings.progress, stop=stop)


def simulate_ahead(job: Job) -> Background[list[pd.DataFrame]] | None:
    """The random grasps, simulated by the executor's worker processes from the stage's start, while this process
    opens the job's MLflow run (collect comes first). Not when the trials would run in this process, nor in active
    rounds, which need a model."""
    if job.settings.collect.sampling == "active" or not job.executor.beside:
        return None
    return Background(partial(_simulated, job), "collection")


NAME = "collect"
STAGE = Stage(NAME, collect, ahead=simulate_ahead)

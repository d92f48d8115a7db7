"""The collect stage: simulate the dataset's grasps (at random, or in active rounds) and write it."""

from __future__ import annotations

import logging
import shutil
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Annotated

import pandas as pd

from graspexp.core.background import Background
from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.dataset import GraspOutcome, load_dataset, write_dataset
from graspexp.learn.active import SAMPLINGS, ActiveSampling, ChoosingModel, collect_actively
from graspexp.learn.classifiers import check_classifier
from graspexp.learn.coverage import coverage
from graspexp.learn.geometry import surface_step
from graspexp.learn.registries import CLASSIFIERS
from graspexp.sim.simulator import COLLECT_STREAM, Perturbations
from graspexp.stages.job import Job, expected_poses
from graspexp.stages.scene import Scene
from graspexp.stages.stage import STAGES, Stage
from graspexp.stages.surfaces import write_clouds
from graspexp.stages.tables import TABLES, check_collection, collected_on_tables, table_metrics, write_table_views

log = logging.getLogger("graspexp")


@dataclass(frozen=True)
class CollectSettings:
    """How the dataset is collected: its size, resuming, robustness nudges, sampling (the executor runs its trials)."""

    num_grasps: Annotated[int, Spec("grasps to simulate (the report's 250): per object, or per table with "
                                    "collect.tables", ge=1)] = 250
    tables: Annotated[int, Spec("0: each object alone; N: N tables of scene= (pile or packed) drawn from the object "
                                "set, collect.num_grasps candidates drawn on each table's view and each tried from "
                                "the table as it settled, the neighbours in the hand's way", ge=0)] = 0
    progress: Annotated[bool, Spec("show a progress bar")] = True
    resume: Annotated[bool | str, Spec("true: take the finished chunks of the latest run of this scene under "
                                       "outputs/; or a run directory",
                                       allowed="true, false or the run directory of an earlier collection")] = False
    perturbations: Annotated[int, Spec("K > 0: K extra trials per grasp with its pose nudged: the robustness "
                                       "column", ge=0)] = 0
    perturb_position_std: Annotated[float, Spec("std of those nudges per axis", "m", ge=0)] = 0.005
    perturb_rotation_std: Annotated[float, Spec("std of their angle", "rad", ge=0)] = 0.05
    sampling: Annotated[str, Spec("random: grasp ids 0 to num_grasps-1; active: rounds spend num_grasps where "
                                  "the classifier is least sure (see active)", choices=SAMPLINGS)] = "random"
    coverage_reference: Annotated[str | None, Spec(
        "a dataset file, or a folder searched for dataset.parquet files: their successful grasps of this gripper and "
        "object are the reference the collect/coverage metric measures against; null: no coverage",
        allowed="a dataset file or folder, or null")] = None

    @property
    def robustness(self) -> Perturbations:
        return Perturbations(self.perturbations, self.perturb_position_std, self.perturb_rotation_std)




def collect(job: Job) -> None:
    settings = job.settings.collect
    if settings.tables:
        write_table_views(job)  # what a geometry model reads of each table, made while the workers run its grasps
        df = job.ahead_or(NAME, partial(collected_on_tables, job))
    else:
        write_clouds(job.scene.members, job.run_dir)  # what a geometry model reads of each object
        if settings.sampling == "active":
            store = job.resumed_store(NAME, COLLECT_STREAM)
            df = _collect_actively(job, lambda ids: job.simulated([(job.scene, store)], COLLECT_STREAM, ids)[0])
        else:
            df = pd.concat(job.ahead_or(NAME, partial(_simulated, job)), ignore_index=True)
    path = write_dataset(df, job.run_dir, scene=job.scene.record)
    found = {"grasps": len(df), "success_rate": float(df["success"].mean())}
    found.update({f"outcome_{o.value}": float((df["outcome"] == o.value).mean()) for o in GraspOutcome})
    found["unstable_rate"] = found["outcome_unstable"]
    if settings.tables:
        found.update(table_metrics(df))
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
    tunable = CLASSIFIERS.build(s.classifier, features=job.scene.features, seed=s.seed)
    with job.scene.simulator() as simulator:  # one scene scores every round's pool
        return collect_actively(s.active, s.collect.num_grasps, simulate,
                                partial(expected_poses, simulator, COLLECT_STREAM),
                                ChoosingModel(tunable, s.train, s.seed))


def _simulated(job: Job, stop: threading.Event | None = None) -> list[pd.DataFrame]:
    """collect.num_grasps random grasps per object: a set's members are simulated as runs of each alone would be."""
    members = job.member_stores(NAME, COLLECT_STREAM)
    return job.simulated(members, COLLECT_STREAM, list(range(job.settings.collect.num_grasps)), stop)


def simulate_ahead(job: Job) -> Background[list[pd.DataFrame]] | None:
    """The random grasps (or the tables' grasps), simulated by the executor's worker processes from the stage's start,
    while this process opens the job's MLflow run (collect comes first). Not when the trials would run in this
    process, nor in active rounds, which need a model."""
    if job.settings.collect.tables:
        return job.in_background(partial(collected_on_tables, job), "collection on tables")
    if job.settings.collect.sampling == "active":
        return None
    return job.in_background(partial(_simulated, job), "collection")


def check(scene: Scene, run_dir: Path, stages: Sequence[str]) -> None:
    """Active rounds need one object and a pose feature set, and budget for more than their initial grasps; the
    coverage reference's files load; a resume folder exists; labels of robustness need the nudges that score it."""
    s = scene.settings
    collect, active = s.collect, s.active
    if collect.tables:
        if collect.sampling == "active":
            raise ConfigError("collect.sampling", "active", "random with collect.tables (active rounds choose "
                              "among one object's candidates)")
        check_collection(scene)
    if collect.sampling == "active":
        check_classifier(s.classifier, s.seed)  # the rounds choose with it
        if len(scene.library) > 1:
            raise ConfigError("collect.sampling", collect.sampling, "random for an object set")
        if surface_step(scene.features) is not None:
            raise ConfigError("collect.sampling", "active", "random with features=geometry",
                              "active rounds rank candidates by their pose alone; use a pose feature set for them")
        if active.initial >= collect.num_grasps:
            raise ConfigError("active.initial", active.initial, f"fewer than collect.num_grasps "
                              f"({collect.num_grasps}) with collect.sampling=active",
                              "raise collect.num_grasps (e.g. 2000) or lower active.initial and active.batch")
    if collect.coverage_reference is not None:
        reference_grasps(collect.coverage_reference)  # every file there loads
    if isinstance(collect.resume, str) and not Path(collect.resume).is_dir():
        raise ConfigError("collect.resume", collect.resume, "true, false or the run directory of an earlier collection")
    labelled = collect.sampling == "active" or ("train" in stages and s.train.dataset is None)
    if s.train.target == "robust" and collect.perturbations == 0 and labelled:
        raise ConfigError("train.target", "robust", "grasps with robustness scores",
                          "collect them with collect.perturbations=K (K > 0)")


NAME = "collect"
STAGE = STAGES.register(NAME)(Stage(
    NAME, "collect.num_grasps trials of random candidates (or active rounds), run by the executor",
    collect, sections={"collect": CollectSettings, "active": ActiveSampling},
    writes=("dataset.parquet", "dataset.csv", "surfaces/", "views/", f"chunks/{NAME}/", f"chunks/{TABLES}/"),
    check=check,
    simulates=lambda scene: scene, ahead=simulate_ahead))

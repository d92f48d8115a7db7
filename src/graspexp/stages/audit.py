"""The audit stage: how far a dataset's labels can be trusted.

A sample of its usable grasps is executed again (graspexp.sim.audit): agreement with the stored label,
identical final poses, and how often the label flips under small nudges. The flip rate caps what any
classifier can learn from these labels; `nudged_roc_auc` says by how much: the ROC AUC of each grasp's
nudged success share as its score. At 0.01 mm that estimates what a classifier that knew every grasp's
odds under pure chaos would reach, the ceiling the labels put on any; at 1 mm, what one that resolves
poses no finer than a millimetre would. With few nudges per grasp the share is coarse (thirds, for 3)
and the estimate errs low.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Annotated

import numpy as np
import pandas as pd

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.dataset import FINAL_POSE_COLUMNS, dataset_scene, load_dataset, usable_rows, write_dataset
from graspexp.execution.chunks import ChunkStore, fingerprint
from graspexp.execution.driver import run_chunked
from graspexp.execution.executors import Executor
from graspexp.learn.metrics import roc_auc
from graspexp.sim.audit import AuditLevel, AuditSettings, audit_task
from graspexp.sim.simulator import SceneSpec
from graspexp.stages.job import Job
from graspexp.stages.pictures import scene_names
from graspexp.stages.stage import STAGES, Input, Source, Stage

log = logging.getLogger("graspexp")


@dataclass(frozen=True)
class AuditStageSettings(AuditSettings):
    """The label audit, and the dataset it re-executes."""

    dataset: Annotated[str | None, Spec("a dataset.parquet; null: this run's own",
                                        allowed="a dataset file path, or null")] = None




def audit(job: Job) -> None:
    s = job.settings
    dataset = job.dataset_from(s.audit.dataset, KEY)
    names = scene_names(dataset)
    own = (job.scene.names["gripper"], job.scene.names["object"])
    if names != {own}:
        raise ConfigError(KEY, str(s.audit.dataset), f"a dataset of gripper={own[0]} object={own[1]} "
                          f"(it holds {sorted(names)})", "audit with the same config the dataset was collected with")
    table = audit_grasps(job.spec, usable_rows(dataset), s.audit, job.run_dir / "chunks" / "audit", job.executor)
    found = audit_figures(table, s.audit.levels)
    path = write_dataset(table, job.run_dir, "audit", scene=job.scene.record)
    job.log_metrics("audit", found)
    job.log_artifacts(path)
    log.info("audit of %d grasps: agreement %.3f, identical final poses %.3f, %s", found["grasps"],
             found["agreement"], found["pose_identical"],
             ", ".join(f"{k} {v:.3f}" for k, v in found.items() if k.startswith(("flip_rate", "unstable_rate"))))


def audit_grasps(spec: SceneSpec, dataset: pd.DataFrame, settings: AuditSettings, folder: Path,
                 executor: Executor) -> pd.DataFrame:
    """Re-execute a seeded sample of the rows of `dataset` (its usable rows: the stage passes those) in fresh worker
    processes, each nudged `perturbations` times per level; returns one row per grasp: its label, the label again,
    whether the final pose is identical, and per level the nudged runs, how many were judged and how many flipped."""
    sample = dataset.sample(n=min(settings.grasps, len(dataset)), random_state=spec.seed).sort_values("grasp_id")
    reference = {int(row["grasp_id"]): {col: row[col] for col in ["success", *FINAL_POSE_COLUMNS]}
                 for _, row in sample.iterrows()}
    levels, count = list(settings.levels), settings.perturbations
    task = partial(audit_task, reference=reference, levels=tuple(levels), count=count)
    store = ChunkStore(folder, fingerprint(spec, f"audit:{sorted(reference)}:{levels}:{count}"))
    return run_chunked(spec, task, sorted(reference), store, executor, fresh_processes=True)


def audit_figures(table: pd.DataFrame, levels: tuple[AuditLevel, ...]) -> dict[str, float]:
    """Agreement, identical poses, and per level the flip rate, the unstable rate and the nudged ROC AUC."""
    metrics = {
        "grasps": float(len(table)),
        "agreement": float((table["label"] == table["label_again"]).mean()),
        "pose_identical": float(table["pose_identical"].mean()),
    }
    for level in levels:
        judged = table[f"judged_{level.name}"].sum()
        metrics[f"flip_rate_{level.name}"] = float(table[f"flips_{level.name}"].sum() / judged) if judged else np.nan
        runs = table[f"runs_{level.name}"].sum()  # rows of a worker that died twice have none
        metrics[f"unstable_rate_{level.name}"] = float(1.0 - judged / runs) if runs else np.nan
        metrics[f"nudged_roc_auc_{level.name}"] = nudged_roc_auc(table, level.name)
    return metrics


def nudged_roc_auc(table: pd.DataFrame, level: str) -> float:
    """ROC AUC of the share of a grasp's judged nudged runs that succeed, scored against its label
    (NaN without both labels); grasps with no judged run are left out."""
    rows = table[table[f"judged_{level}"] > 0]
    flips, judged = rows[f"flips_{level}"], rows[f"judged_{level}"]
    return roc_auc(rows["label"], np.where(rows["label"], judged - flips, flips) / judged)


KEY = "audit.dataset"
DATASET = Input(KEY, "dataset.parquet", partial(load_dataset, key=KEY), "a dataset")
STAGE = STAGES.register("audit")(Stage(
    "audit", "re-executes a seeded sample of a dataset's usable rows in fresh processes, plain and nudged", audit,
    sections={"audit": AuditStageSettings}, reads=(DATASET,), writes=("audit.parquet", "audit.csv", "chunks/audit/"),
    source=Source(DATASET, partial(dataset_scene, key=KEY)), simulates=lambda scene: scene, one_object=True))

"""The label audit: how far a dataset's labels can be trusted.

A sample of a dataset's usable grasps (those training learns from) is executed again in fresh worker
processes (agreement with the stored label, and whether the final object pose is bit-identical), then
under small pose perturbations (how often the label flips). The flip rate caps what any classifier can
learn from these labels; `nudged_roc_auc` says by how much: the ROC AUC of each grasp's nudged success
share as its score. At 0.01 mm that estimates what a classifier that knew every grasp's odds under pure
chaos would reach, the ceiling the labels put on any; at 1 mm, what one that resolves poses no finer than
a millimetre would. With few nudges per grasp the share is coarse (thirds, for 3) and the estimate errs
low. A perturbed trial that ends `unstable` has no label, as in training: it is
counted apart (the unstable rate), not as a flip.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import pandas as pd
from sklearn.metrics import roc_auc_score

from graspexp.collect import ChunkStore, fingerprint, run_chunked
from graspexp.simulator import AUDIT_KEY, COLLECT_STREAM, Perturbations, SceneSpec, Simulator, result_row
from graspexp.trial import GraspOutcome

FINAL_POSE = ["final_x", "final_y", "final_z", "final_qx", "final_qy", "final_qz", "final_qw"]


@dataclass(frozen=True)
class AuditLevel:
    """One perturbation size: Gaussian `position_std` (m per axis) and `rotation_std` (rad)."""

    position_std: float
    rotation_std: float

    @property
    def name(self) -> str:
        return f"{self.position_std * 1000:g}mm"


def audit_task(simulator: Simulator, ids: list[int], reference: dict[int, dict[str, Any]],
               levels: tuple[AuditLevel, ...], count: int) -> list[dict[str, Any]]:
    rows = []
    for grasp_id in ids:
        stored = reference[grasp_id]
        again = result_row(simulator.trial(simulator.candidate(COLLECT_STREAM, grasp_id)))
        row = {
            "grasp_id": grasp_id,
            "label": bool(stored["success"]),
            "label_again": bool(again["success"]),
            "pose_identical": all(again[col] == stored[col] for col in FINAL_POSE),
        }
        for index, level in enumerate(levels):
            nudged = simulator.perturbed_trials(COLLECT_STREAM, grasp_id, (AUDIT_KEY, index),
                                                Perturbations(count, level.position_std, level.rotation_std))
            judged = [result for result in nudged if result.outcome.value not in GraspOutcome.unusable()]
            row[f"runs_{level.name}"] = len(nudged)
            row[f"judged_{level.name}"] = len(judged)
            row[f"flips_{level.name}"] = sum(result.success != row["label"] for result in judged)
        rows.append(row)
    return rows


def audit_dataset(spec: SceneSpec, dataset: pd.DataFrame, grasps: int, levels: list[AuditLevel], count: int,
                  store_folder, workers: int, progress: bool) -> tuple[pd.DataFrame, dict[str, float]]:
    """Re-execute a seeded sample of `grasps` rows of `dataset` (its usable rows: the stage passes those);
    returns the per-grasp table and the summary metrics."""
    sample = dataset.sample(n=min(grasps, len(dataset)), random_state=spec.seed).sort_values("grasp_id")
    reference = {int(row["grasp_id"]): {col: row[col] for col in ["success", *FINAL_POSE]}
                 for _, row in sample.iterrows()}
    task = partial(audit_task, reference=reference, levels=tuple(levels), count=count)
    store = ChunkStore(store_folder, fingerprint(spec, f"audit:{sorted(reference)}:{levels}:{count}"))
    table = run_chunked(spec, task, sorted(reference), store, workers, progress, fresh_processes=True)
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
    return table, metrics


def nudged_roc_auc(table: pd.DataFrame, level: str) -> float:
    """ROC AUC of the share of a grasp's judged nudged runs that succeed, scored against its label
    (NaN without both labels); grasps with no judged run are left out."""
    rows = table[table[f"judged_{level}"] > 0]
    if rows["label"].nunique() < 2:
        return np.nan
    flips, judged = rows[f"flips_{level}"], rows[f"judged_{level}"]
    return float(roc_auc_score(rows["label"], np.where(rows["label"], judged - flips, flips) / judged))

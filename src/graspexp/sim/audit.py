"""The label audit's trials: a sample of a dataset's usable grasps executed again in fresh worker processes
(does the label come out the same, is the final object pose bit-identical), then under small pose
perturbations (how often the label flips). A perturbed trial that ends `unstable` has no label, as in
training: it is counted apart, not as a flip. The stage (graspexp.stages.audit) runs them on the job's executor and turns the table into figures.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any

from graspexp.core.settings import Spec
from graspexp.dataset import FINAL_POSE_COLUMNS, GraspOutcome
from graspexp.sim.simulator import AUDIT_KEY, COLLECT_STREAM, Perturbations, Simulator, result_row


@dataclass(frozen=True)
class AuditLevel:
    """One perturbation size: Gaussian `position_std` (m per axis) and `rotation_std` (rad)."""

    position_std: Annotated[float, Spec("Gaussian std of the nudge per axis", "m", ge=0)]
    rotation_std: Annotated[float, Spec("Gaussian std of the nudge's angle", "rad", ge=0)]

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
            "pose_identical": all(again[col] == stored[col] for col in FINAL_POSE_COLUMNS),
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


@dataclass(frozen=True)
class AuditSettings:
    """How many grasps to re-execute and how hard to nudge them."""

    grasps: Annotated[int, Spec("rows to re-execute (a seeded sample)", ge=1)] = 100
    perturbations: Annotated[int, Spec("nudged re-executions per grasp and level", ge=1)] = 3
    levels: Annotated[tuple[AuditLevel, ...], Spec("nudge sizes: a list of {position_std: m, rotation_std: rad}")] = (
        AuditLevel(0.001, 0.017453), AuditLevel(0.00001, 0.00017453))

"""Turns grasp ids into dataset rows: builds the scene from config and runs the trials of each id.

Each id's randomness comes from (seed, stream, grasp_id) alone, so a row is the same whichever
process or order produced it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from graspexp.core.settings import declared_fields
from graspexp.dataset import FAILURE_COLUMN, FINAL_POSE_COLUMNS, POSE_COLUMNS, QUATERNION_COLUMNS, GraspOutcome
from graspexp.sim.camera import observed
from graspexp.sim.grippers.hand import Hand
from graspexp.sim.objects.object_type import ObjectType
from graspexp.sim.physics import PhysicsSettings
from graspexp.sim.pose import Pose
from graspexp.sim.registries import GRIPPERS, OBJECTS, SAMPLERS
from graspexp.sim.samplers import GraspCandidate, NoCandidate, RestingSurface, build_sampler, perturb
from graspexp.sim.trial import GraspProtocol, TrialResult, expected_grasp, run_trial
from graspexp.sim.world import World

COLLECT_STREAM = 0
EVALUATE_STREAM = 1
ROBUSTNESS_KEY = 1  # rng sub-keys after the grasp id: which kind of perturbation draws from it
AUDIT_KEY = 2


@dataclass(frozen=True)
class Perturbations:
    """`count` extra trials per grasp with its pose nudged by Gaussian noise: `position_std` (m per
    axis) and `rotation_std` (rad, about a random axis)."""

    count: int = 0
    position_std: float = 0.005
    rotation_std: float = 0.05


@dataclass(frozen=True, kw_only=True)
class TrialsSpec:
    """What every plain-data spec a worker builds its simulator from holds: the hand, the object (or the set tables
    draw from), the sampler, the physics and protocol of each trial, the seed, and the camera a view sampler sees."""

    gripper: Mapping[str, Any]
    object: Mapping[str, Any]
    sampler: Mapping[str, Any]
    physics: PhysicsSettings
    protocol: GraspProtocol
    seed: int
    assets: str  # where generated files go (paths.assets): not of the scene, the trials are the same
    plugins: tuple[str, ...] = ()  # the researcher's own modules its components come from, for a worker to import
    camera: Mapping[str, Any] = field(default_factory=lambda: {"type": "none"})  # what a view sampler sees


@dataclass(frozen=True, kw_only=True)
class SceneSpec(TrialsSpec):
    """Plain-data description of a scene of one object, cheap to send to worker processes."""

    robustness: Perturbations = Perturbations()

    @property
    def sees(self) -> bool:
        """Whether the trials read the camera (their sampler draws on its view); else it changes none of them."""
        return "view" in declared_fields(SAMPLERS.get(self.sampler["type"]))

    def simulator(self) -> Simulator:
        """What runs this scene's chunks in a worker (a declutter round's spec makes its own)."""
        return Simulator(self)


class Simulator:
    """One world and one sampler; `run(ids, stream)` yields a row per grasp id. The gripper, the object type and the
    sampler are built from the spec, unless this process built them already (a job's own, graspexp.stages.scene): the
    sampler given must be the one on the object where this world finds it at rest, as the spec's would be."""

    def __init__(self, spec: SceneSpec, gripper: Hand | None = None, obj: ObjectType | None = None,
                 sampler: Any = None) -> None:
        self.spec = spec
        hand = gripper if gripper is not None else \
            GRIPPERS.build(spec.gripper, physics=spec.physics, cache_dir=spec.assets)
        self.object = obj if obj is not None else OBJECTS.build(spec.object, cache_dir=spec.assets)
        self.world = World(spec.physics, self.object, hand)
        self.gripper = self.world.gripper  # the world's own, loaded
        self.sampler = sampler if sampler is not None else build_sampler(
            spec.sampler, self.gripper.geometry, lambda: RestingSurface.of(
                self.object, spec.sampler["type"], self.world.rest_pose, self.world.object_centre),
            lambda: observed(spec.camera, self.object, self.world.rest, spec.seed,
                             f"sampler={spec.sampler['type']}"))

    def rng(self, stream: int, grasp_id: int, *keys: int) -> np.random.Generator:
        return np.random.default_rng([self.spec.seed, stream, grasp_id, *keys])

    def candidate(self, stream: int, grasp_id: int) -> GraspCandidate:
        return self.sampler.sample(self.rng(stream, grasp_id))

    def trial(self, candidate: GraspCandidate) -> TrialResult:
        return run_trial(self.world, candidate, self.spec.protocol)

    def expected_row(self, stream: int, grasp_id: int) -> dict[str, Any]:
        """The pose columns a trial of this id is expected to record (the object still at rest): what a
        planner knows of a candidate before executing it."""
        grasp = expected_grasp(self.world, self.candidate(stream, grasp_id), self.spec.protocol)
        return {"grasp_id": grasp_id, **pose_columns(self.world.rest_pose.inverse() * grasp)}

    def perturbed_trials(
        self, stream: int, grasp_id: int, keys: tuple[int, ...], perturbations: Perturbations
    ) -> list[TrialResult]:
        """The grasp's `count` nudged versions, each drawn from (seed, stream, grasp_id, *keys, k)."""
        nominal = self.candidate(stream, grasp_id)
        return [
            self.trial(perturb(nominal, self.rng(stream, grasp_id, *keys, k), perturbations.position_std,
                               perturbations.rotation_std))
            for k in range(perturbations.count)
        ]

    def run(self, grasp_ids: list[int], stream: int) -> Iterator[dict[str, Any]]:
        """A row per grasp id; a grasp its sampler finds no candidate for is a `failed` row that says so."""
        for grasp_id in grasp_ids:
            try:
                candidate = self.candidate(stream, grasp_id)
            except NoCandidate as error:
                yield failed_row(self.gripper.name, self.object.name, grasp_id, str(error))
                continue
            result = self.trial(candidate)
            yield {
                "grasp_id": grasp_id,
                "gripper": self.gripper.name,
                "object": self.object.name,
                **result_row(result),
                "approach_polar": approach_polar(candidate),
                "robustness": self._robustness(stream, grasp_id),
            }

    def _robustness(self, stream: int, grasp_id: int) -> float:
        """Fraction of the perturbed trials that succeed, unstable ones left out (NaN without any)."""
        if self.spec.robustness.count == 0:
            return math.nan
        results = self.perturbed_trials(stream, grasp_id, (ROBUSTNESS_KEY,), self.spec.robustness)
        judged = [r.success for r in results if r.outcome is not GraspOutcome.UNSTABLE]
        return float(np.mean(judged)) if judged else math.nan

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def approach_polar(candidate: GraspCandidate) -> float:
    """The candidate's approach from straight down (deg): 0 top-down, 90 from the side."""
    return math.degrees(math.acos(max(-1.0, min(1.0, -candidate.direction[2]))))


def failed_row(gripper: str, obj: str, grasp_id: int, failure: str) -> dict[str, Any]:
    """The row of a grasp that was not run: nothing was measured, and `failure` says why."""
    return {"grasp_id": grasp_id, "gripper": gripper, "object": obj, "success": False,
            "outcome": GraspOutcome.FAILED.value, FAILURE_COLUMN: failure}


def pose_columns(pose: Pose) -> dict[str, float]:
    """A grasp pose in the object frame as the dataset's feature columns."""
    return {**dict(zip(POSE_COLUMNS, (*pose.position, *pose.rpy))),
            **dict(zip(QUATERNION_COLUMNS, pose.orientation))}


def result_row(result: TrialResult) -> dict[str, Any]:
    """A trial's measurements as dataset columns (features first, then labels and diagnostics)."""
    final = result.object_pose
    return {
        **pose_columns(result.grasp_in_object),
        "success": result.success,
        "outcome": result.outcome.value,
        "finger_contacts": result.finger_contacts,
        "finger_link_contacts": result.finger_link_contacts,
        "hold_displacement": result.hold_displacement,
        "object_lift": result.object_lift,
        **dict(zip(FINAL_POSE_COLUMNS, (*final.position, *final.orientation))),
    }

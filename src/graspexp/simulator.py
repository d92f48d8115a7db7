"""Turns grasp ids into dataset rows: builds the scene from config and runs one trial per id.

Each id's randomness comes from (seed, stream, grasp_id) alone, so a row is the same whichever
process or order produced it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from graspexp.registry import GRIPPERS, OBJECTS, SAMPLERS
from graspexp.trial import GraspProtocol, run_trial
from graspexp.world import PhysicsSettings, World

COLLECT_STREAM = 0
EVALUATE_STREAM = 1

POSE_COLUMNS = ["rel_x", "rel_y", "rel_z", "roll", "pitch", "yaw"]


@dataclass(frozen=True)
class SceneSpec:
    """Plain-data description of a scene, cheap to send to worker processes."""

    gripper: Mapping[str, Any]
    object: Mapping[str, Any]
    sampler: Mapping[str, Any]
    physics: PhysicsSettings
    protocol: GraspProtocol
    seed: int


class Simulator:
    """One world and one sampler; `run(ids, stream)` yields a row per grasp id."""

    def __init__(self, spec: SceneSpec) -> None:
        self.spec = spec
        self.gripper = GRIPPERS.build(spec.gripper)
        self.object = OBJECTS.build(spec.object)
        self.sampler = SAMPLERS.build(spec.sampler)
        self.world = World(spec.physics, self.object, self.gripper)

    def rng(self, stream: int, grasp_id: int) -> np.random.Generator:
        return np.random.default_rng([self.spec.seed, stream, grasp_id])

    def run(self, grasp_ids: list[int], stream: int) -> Iterator[dict[str, Any]]:
        for grasp_id in grasp_ids:
            candidate = self.sampler.sample(self.rng(stream, grasp_id))
            result = run_trial(self.world, candidate, self.spec.protocol)
            pose = result.grasp_in_object
            row: dict[str, Any] = {
                "grasp_id": grasp_id,
                "gripper": self.gripper.name,
                "object": self.object.name,
                **dict(zip(POSE_COLUMNS, (*pose.position, *pose.rpy))),
                **dict(zip(("qx", "qy", "qz", "qw"), pose.orientation)),
                "approach_polar": math.degrees(math.acos(max(-1.0, min(1.0, -candidate.direction[2])))),
                "success": result.success,
                "outcome": result.outcome.value,
                "finger_contacts": result.finger_contacts,
                "object_lift": result.object_lift,
            }
            yield row

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

"""Grasp candidate samplers: where the gripper comes from and how it is turned."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import pybullet as pb

from graspexp.geometry import quaternion_facing
from graspexp.registry import SAMPLERS


@dataclass(frozen=True)
class GraspCandidate:
    """An approach `direction` (unit vector, gripper towards object), the TCP `orientation`
    (quaternion x, y, z, w) and the start `distance` (m) of the TCP from the object centre."""

    direction: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    distance: float


@SAMPLERS.register("hemisphere")
class HemisphereSampler:
    """Approach directions uniform over a spherical cap above the object, polar angle measured from
    straight down; the TCP faces the centre, turned by a uniform roll about the approach axis, then
    perturbed by Gaussian noise on roll, pitch and yaw (rad)."""

    def __init__(
        self, polar_min_deg: float, polar_max_deg: float, distance: float, orientation_noise: float
    ) -> None:
        self.cos_range = (math.cos(math.radians(polar_max_deg)), math.cos(math.radians(polar_min_deg)))
        self.distance = float(distance)
        self.orientation_noise = float(orientation_noise)

    def sample(self, rng: np.random.Generator) -> GraspCandidate:
        cos_polar = rng.uniform(*self.cos_range)
        azimuth = rng.uniform(-math.pi, math.pi)
        sin_polar = math.sqrt(max(0.0, 1.0 - cos_polar**2))
        outward = np.array([sin_polar * math.cos(azimuth), sin_polar * math.sin(azimuth), cos_polar])
        facing = quaternion_facing(-outward, roll=rng.uniform(-math.pi, math.pi))
        noise = pb.getQuaternionFromEuler(rng.normal(0.0, self.orientation_noise, size=3).tolist())
        orientation = pb.multiplyTransforms((0, 0, 0), facing, (0, 0, 0), noise)[1]
        return GraspCandidate(tuple((-outward).tolist()), tuple(orientation), self.distance)

"""The simulated world: one PyBullet client, a ground plane, one object and one gripper.

Every trial starts from a freshly reset simulation with the bodies reloaded and the object put back in
the pose it settled into once, at start-up. PyBullet's `restoreState` alone keeps contact caches and
pair orderings from earlier trials, which made outcomes depend on trial history; a full reset does not.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import pybullet as pb
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from graspexp.geometry import Pose
from graspexp.grippers import Gripper
from graspexp.objects import GraspObject


@dataclass(frozen=True)
class PhysicsSettings:
    """Solver settings. `global_cfm` softens contacts slightly, which keeps grasps from chattering;
    `deterministic_overlapping_pairs` sorts contact pairs so results do not depend on memory layout."""

    time_step: float = 1.0 / 240.0
    solver_iterations: int = 50
    global_cfm: float = 1e-3
    deterministic_overlapping_pairs: bool = True
    gravity: float = -9.81
    settle_duration: float = 1.0
    gui: bool = False


@dataclass(frozen=True)
class BodyState:
    """A body's pose and velocity, enough to put a resting object back exactly."""

    pose: Pose
    linear_velocity: tuple[float, float, float]
    angular_velocity: tuple[float, float, float]


class World:
    """Owns one PyBullet client; `reset(tcp)` rebuilds the scene with the gripper's TCP at `tcp`."""

    def __init__(self, physics: PhysicsSettings, obj: GraspObject, gripper: Gripper) -> None:
        self.physics = physics
        self.object = obj
        self.gripper = gripper
        self.client = BulletClient(connection_mode=pb.GUI if physics.gui else pb.DIRECT)
        self.client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.plane = -1
        self.steps = 0  # simulation steps taken by trials, for benchmarks
        self._rest = self._settle()
        self.object_centre_local = self._centre_in_object_frame()

    def _build_ground(self) -> None:
        c = self.client
        c.resetSimulation()
        c.setGravity(0.0, 0.0, self.physics.gravity)
        c.setPhysicsEngineParameter(
            fixedTimeStep=self.physics.time_step,
            numSolverIterations=self.physics.solver_iterations,
            globalCFM=self.physics.global_cfm,
            deterministicOverlappingPairs=int(self.physics.deterministic_overlapping_pairs),
        )
        self.plane = c.loadURDF("plane.urdf")

    def _settle(self) -> BodyState:
        """Drop the object onto the plane from just above it and let it come to rest."""
        self._build_ground()
        body = self.object.load(self.client, Pose.from_xyz_rpy((0.0, 0.0, 0.0), self.object.rest_rpy))
        lowest = self.client.getAABB(body)[0][2]
        frame = self.object.frame(self.client)
        self.client.resetBasePositionAndOrientation(
            body, *self._com_pose_for(Pose((0.0, 0.0, frame.position[2] - lowest + 0.002), frame.orientation))
        )
        for _ in range(max(1, round(self.physics.settle_duration / self.physics.time_step))):
            self.client.stepSimulation()
        linear, angular = self.client.getBaseVelocity(body)
        return BodyState(self.object.frame(self.client), tuple(linear), tuple(angular))

    def _com_pose_for(self, frame: Pose) -> tuple:
        info = self.client.getDynamicsInfo(self.object.body, -1)
        com = frame * Pose(tuple(info[3]), tuple(info[4]))
        return com.position, com.orientation

    def _centre_in_object_frame(self) -> tuple[float, float, float]:
        """The centre of the object's bounding box, in its own frame: where grasps aim."""
        low, high = self.client.getAABB(self.object.body)
        centre = tuple((a + b) / 2.0 for a, b in zip(low, high))
        return (self._rest.pose.inverse() * Pose(centre)).position

    @property
    def rest_pose(self) -> Pose:
        return self._rest.pose

    @property
    def object_centre(self) -> tuple[float, float, float]:
        """The grasp aim point in the world, with the object at rest."""
        return (self._rest.pose * Pose(self.object_centre_local)).position

    def reset(self, tcp: Pose) -> None:
        """A fresh simulation: plane, the object as it settled, the gripper open with its TCP at `tcp`."""
        self._build_ground()
        self.object.load(self.client, self._rest.pose)
        self.client.resetBaseVelocity(self.object.body, self._rest.linear_velocity, self._rest.angular_velocity)
        self.gripper.load(self.client, tcp)

    def step(self) -> None:
        self.steps += 1
        self.client.stepSimulation()
        if self.physics.gui:
            time.sleep(self.physics.time_step)

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

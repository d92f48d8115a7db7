"""The simulated world: one PyBullet client, a ground plane, one object and one gripper.

The bodies are loaded once. Every trial starts from that scene restored, with the object put back in
the pose it settled into at start-up. PyBullet's `restoreState` puts back poses and velocities but not
Bullet's contact caches, whose points from the last trial warm-start the next one's contacts, so
outcomes depended on trial history. Stepping twice with the bodies parked far apart empties them first.
A trial then ends bit for bit as it does as the first trial of a new world (tested), and no URDF is
reloaded per trial.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from graspexp.core.settings import Spec
from graspexp.sim.engine import connect
from graspexp.sim.objects import GraspObject
from graspexp.sim.pose import Pose

if TYPE_CHECKING:  # a gripper may be sized for the physics (graspexp.sim.grippers.parallel_jaw imports this module)
    from graspexp.sim.grippers import Hand


@dataclass(frozen=True)
class PhysicsSettings:
    """Solver settings. `global_cfm` softens contacts slightly, which keeps grasps from chattering;
    `deterministic_overlapping_pairs` sorts contact pairs so results do not depend on memory layout;
    `friction_anchors` pins each sticking contact where it first touched: without it a held object creeps
    out of the fingers by solver drift, and when it falls depends on the last micrometre of the grasp."""

    time_step: Annotated[float, Spec("simulation step", "s", gt=0)] = 1.0 / 240.0
    solver_iterations: Annotated[int, Spec("constraint solver iterations per step", ge=1)] = 50
    global_cfm: Annotated[float, Spec("constraint force mixing: softens contacts", ge=0)] = 1e-3
    deterministic_overlapping_pairs: Annotated[bool, Spec("sort contact pairs: results independent of memory "
                                                          "layout")] = True
    friction_anchors: Annotated[bool, Spec("pin sticking contacts where they touched")] = True
    gravity: Annotated[float, Spec("gravity along z", "m/s^2", lt=0)] = -9.81
    settle_duration: Annotated[float, Spec("time the object settles before the first trial", "s", ge=0)] = 1.0
    gui: Annotated[bool, Spec("open PyBullet's GUI and pace trials in real time (needs a display)")] = False


@dataclass(frozen=True)
class BodyState:
    """A body's pose and velocity, enough to put a resting object back exactly."""

    pose: Pose
    linear_velocity: tuple[float, float, float]
    angular_velocity: tuple[float, float, float]


class _CachedClient(BulletClient):
    """A BulletClient that keeps each function wrapper it makes. BulletClient builds a new one on every
    attribute access (about 1 us), and a trial makes thousands of calls."""

    def __getattr__(self, name: str) -> object:
        attribute = super().__getattr__(name)
        if name != "disconnect":  # BulletClient marks itself disconnected when this is looked up
            setattr(self, name, attribute)
        return attribute


# Where the object and the gripper wait while contact caches empty: far from the plane and each other.
_PARKED = ((50.0, 0.0, 50.0), (-50.0, 0.0, 50.0))
_FLUSH_STEPS = 2  # one parked step left a cached contact in a measured case; two leave none


class World:
    """Owns one PyBullet client; `reset(tcp)` restores the scene with the gripper's TCP at `tcp`."""

    def __init__(self, physics: PhysicsSettings, obj: GraspObject, gripper: Hand) -> None:
        self.physics = physics
        self.object = obj
        self.gripper = gripper
        self.client = connect(_CachedClient, gui=physics.gui)
        self.client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.plane = -1
        self.steps = 0  # simulation steps taken by trials, for benchmarks
        self._rest = self._settle()
        self.object_centre_local = self._centre_in_object_frame()
        self._scene = self._build_scene()

    def _build_ground(self) -> None:
        self.plane = build_ground(self.client, self.physics)

    def _settle(self) -> BodyState:
        self._build_ground()
        return settle(self.client, self.physics, self.object)

    def _build_scene(self) -> int:
        """Plane, object and gripper, loaded once with nothing touching; returns the saved state."""
        self._build_ground()
        self._anchor_friction(self.object.load(self.client, Pose(_PARKED[0])))
        self._anchor_friction(self.gripper.load(self.client, Pose(_PARKED[1])))
        return self.client.saveState()

    def _anchor_friction(self, body: int) -> None:
        anchor_friction(self.client, self.physics, body)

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
        """The scene as built, the object as it settled, the gripper open with its TCP at `tcp`."""
        c = self.client
        self.gripper.release()
        for body, position in zip((self.object.body, self.gripper.body), _PARKED):
            c.resetBasePositionAndOrientation(body, position, (0.0, 0.0, 0.0, 1.0))
        for _ in range(_FLUSH_STEPS):
            c.stepSimulation()
        c.restoreState(self._scene)
        self.object.place(c, self._rest.pose, self._rest.linear_velocity, self._rest.angular_velocity)
        self.gripper.place(tcp)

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


def build_ground(client: BulletClient, physics: PhysicsSettings) -> int:
    """An empty world with the solver settings and the ground plane; returns the plane's body id."""
    client.resetSimulation()
    client.setGravity(0.0, 0.0, physics.gravity)
    client.setPhysicsEngineParameter(
        fixedTimeStep=physics.time_step,
        numSolverIterations=physics.solver_iterations,
        globalCFM=physics.global_cfm,
        deterministicOverlappingPairs=int(physics.deterministic_overlapping_pairs),
    )
    return client.loadURDF("plane.urdf")


def anchor_friction(client: BulletClient, physics: PhysicsSettings, body: int) -> None:
    if physics.friction_anchors:
        for link in range(-1, client.getNumJoints(body)):
            client.changeDynamics(body, link, frictionAnchor=1)


# A found rest (rest_rpy null): after settle_duration the object steps on until it moves slower than these for
# REST_STEADY seconds, for at most REST_CAP seconds (an object that rolls on is taken where the cap finds it).
REST_SPEED = 1e-3  # m/s
REST_SPIN = 1e-2  # rad/s
REST_STEADY = 0.1  # s
REST_CAP = 10.0  # s


def settle(client: BulletClient, physics: PhysicsSettings, obj: GraspObject) -> BodyState:
    """Load the object into a built ground, drop it onto the plane from just above it in its drop orientation
    and let it come to rest; the object learns its height at rest. Returns its state there."""
    body = obj.load(client, Pose((0.0, 0.0, 0.0), obj.drop_orientation()))
    anchor_friction(client, physics, body)
    lowest = client.getAABB(body)[0][2]
    frame = obj.frame(client)
    obj.place(client, Pose((0.0, 0.0, frame.position[2] - lowest + 0.002), frame.orientation))
    for _ in range(max(1, round(physics.settle_duration / physics.time_step))):
        client.stepSimulation()
    if obj.rest_rpy is None:
        steady, needed = 0, max(1, round(REST_STEADY / physics.time_step))
        for _ in range(round(REST_CAP / physics.time_step)):
            linear, angular = client.getBaseVelocity(body)
            steady = steady + 1 if math.hypot(*linear) < REST_SPEED and math.hypot(*angular) < REST_SPIN else 0
            if steady >= needed:
                break
            client.stepSimulation()
    low, high = client.getAABB(body)
    obj.settled(high[2] - low[2])
    linear, angular = client.getBaseVelocity(body)
    return BodyState(obj.frame(client), tuple(linear), tuple(angular))


def rest_orientation(physics: PhysicsSettings, obj: GraspObject) -> tuple[float, float, float]:
    """The roll, pitch and yaw (rad) the object rests in: its `rest_rpy`, or where a world of its own finds it
    settling, as every world of the scene does."""
    if obj.rest_rpy is not None:
        return obj.rest_rpy
    client = connect()
    try:
        client.setAdditionalSearchPath(pybullet_data.getDataPath())
        build_ground(client, physics)
        return settle(client, physics, obj).pose.rpy
    finally:
        client.disconnect()

"""What an object is to the world, the trial and the samplers, whatever its type: the one interface an object type
implements (`ObjectType`: what can be loaded, its mass, friction, rest and surfaces, built once per job from its
config), a body of a type in one world (`ObjectInstance`), and how a type comes to rest alone on the ground (`Rest`).

Poses are of the object's own frame (for a URDF, its base frame), the frame a dataset records grasp poses in.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
import pybullet_data
import trimesh
from pybullet_utils.bullet_client import BulletClient

from graspexp.core.settings import Spec
from graspexp.sim.engine import connect
from graspexp.sim.meshes import ConvexHulls
from graspexp.sim.physics import (
    LateralFriction,
    PhysicsSettings,
    RollingFriction,
    SpinningFriction,
    anchor_friction,
    build_ground,
)
from graspexp.sim.pose import Pose

Scale = Annotated[float, Spec("global scaling of the model", gt=0)]
RestRpy = Annotated[tuple[float, float, float] | None, Spec(
    "the orientation it is dropped in; null: dropped in a random orientation drawn from rest_seed and settled "
    "until at rest", "rad", allowed="a list of 3 numbers or null")]
ApproachDepth = Annotated[float | None, Spec(
    "where a grasp's TCP stops past the centre (negative: short of it); null: a fifth of its height at rest, "
    "short of the centre", "m", allowed="a number or null")]
DEPTH_PER_HEIGHT = -0.2  # approach_depth null: the TCP stops a fifth of the height at rest short of the centre
# (the cube's 5 cm give its -0.01 m)


@dataclass(frozen=True, kw_only=True)
class ObjectParameters:
    """The parameters every object type takes, declared once: a type's own `Parameters` subclass this and add
    theirs, or give one another default (the registry, the config schema and the reference read the fields)."""

    scale: Scale = 1.0
    mass: Annotated[float, Spec("mass", "kg", gt=0)] = 0.1
    lateral_friction: LateralFriction = 1.0
    spinning_friction: SpinningFriction = 0.1
    rolling_friction: RollingFriction = 0.0
    rest_rpy: RestRpy = None
    rest_seed: Annotated[int, Spec("seed of the drop when rest_rpy is null (not the run's seed: the object rests the "
                                   "same way in every run)", ge=0, le=2**32 - 1)] = 0
    approach_depth: ApproachDepth = None
    symmetry: Annotated[int, Spec("n-fold symmetry about its vertical at rest (features=symmetric)", ge=1)] = 1


class ObjectType(ABC):
    """A rigid object that can be loaded into a world, what every object type is to the world and the samplers.

    `rest_rpy` (rad) is the orientation it is dropped in, so it settles on the face a person would expect
    (the duck stands on its bottom only with roll pi/2); null drops it in a random orientation drawn from
    `rest_seed` and lets it settle until at rest, the same way for every run seed. Mass in kg; friction
    coefficients are unitless. `approach_depth` (m) is where a grasp's TCP stops, past the object's centre
    (negative: short of it): it depends on the object's size (null: a fifth of its height at rest, short of
    the centre), and the protocol can override it. `symmetry`: the object looks the same after 1/n of a turn
    about the vertical it rests with; features=symmetric folds grasp angles by it, and the simulation does not
    read it. `dynamics` are the changeDynamics keywords a body of it gets: its mass and friction, and the principal
    moments of inertia (kg m^2) a type passes as `inertia` (else PyBullet's from the collision shapes' bounds).

    A type implements `create_body` (however it loads: a URDF, createMultiBody), `surface_mesh` and
    `collision_hulls`, and says in `source` what it is made from.
    """

    source: str  # what it is made from (a file), for messages

    def __init__(self, *, name: str, parameters: ObjectParameters,
                 inertia: tuple[float, float, float] | None = None) -> None:
        p = parameters
        self.name = name
        self.scale = float(p.scale)
        self.mass = float(p.mass)
        self.friction = dict(
            lateralFriction=float(p.lateral_friction),
            spinningFriction=float(p.spinning_friction),
            rollingFriction=float(p.rolling_friction),
        )
        self.rest_rpy = None if p.rest_rpy is None else tuple(p.rest_rpy)
        self.rest_seed = int(p.rest_seed)
        self.approach_depth = None if p.approach_depth is None else float(p.approach_depth)
        self.symmetry = int(p.symmetry)
        self.dynamics: dict[str, Any] = {"mass": self.mass, **self.friction}
        if inertia is not None:  # in the same call: a mass alone makes PyBullet recompute the bounding-box inertia
            self.dynamics["localInertiaDiagonal"] = list(inertia)

    @abstractmethod
    def create_body(self, client: BulletClient, frame: Pose) -> int:
        """A body of this type in `client`, its own frame at `frame`, with its `dynamics`; returns its id."""

    @abstractmethod
    def surface_mesh(self) -> trimesh.Trimesh:
        """The object's surface in its own frame at its scale (m): what a sampler ray-casts and pictures show; a
        copy the caller may move. Closed where the source mesh is."""

    @abstractmethod
    def collision_hulls(self) -> ConvexHulls:
        """The convex hulls PyBullet collides, in its own frame at its scale (m), the frame of `surface_mesh()`:
        what the fingers touch."""

    def surface_points(self, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """`count` points (m, (count, 3), the frame of `surface_mesh()`) uniform by area on the outer surface of
        the collision hulls, with their unit outward normals (count, 3): the surface the physics has, not the
        visual one, the same for the same seed."""
        return self.collision_hulls().surface_points(count, seed)

    def drop_orientation(self) -> tuple[float, float, float, float]:
        """The orientation it is dropped in before it settles: `rest_rpy`, or a uniform random one from
        `rest_seed`."""
        if self.rest_rpy is not None:
            return Pose.from_xyz_rpy((0.0, 0.0, 0.0), self.rest_rpy).orientation
        q = np.random.default_rng([self.rest_seed]).normal(size=4)
        return tuple((q / np.linalg.norm(q)).tolist())

    def approach_depth_at(self, height: float) -> float:
        """Its approach depth, once its height at rest (m) is known: its own, else derived from the height."""
        return self.approach_depth if self.approach_depth is not None else DEPTH_PER_HEIGHT * height


class ObjectInstance:
    """A body of an object type in one world. PyBullet places and reports a body's centre of mass frame; an
    instance puts and reads the object's own frame."""

    def __init__(self, kind: ObjectType, client: BulletClient, body: int) -> None:
        self.kind, self.client, self.body = kind, client, body
        info = client.getDynamicsInfo(body, -1)
        self._com_in_frame = Pose(tuple(info[3]), tuple(info[4]))  # read once: frame() runs at every check
        self._frame_in_com = self._com_in_frame.inverse()

    @classmethod
    def load(cls, kind: ObjectType, client: BulletClient, frame: Pose) -> ObjectInstance:
        return cls(kind, client, kind.create_body(client, frame))

    @property
    def name(self) -> str:
        return self.kind.name

    def place(
        self,
        frame: Pose,
        linear_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
        angular_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Move the object's frame to `frame`, with this velocity (PyBullet places the centre of mass)."""
        com = frame * self._com_in_frame
        self.client.resetBasePositionAndOrientation(self.body, com.position, com.orientation)
        self.client.resetBaseVelocity(self.body, linear_velocity, angular_velocity)

    def frame(self) -> Pose:
        """The object's frame now (PyBullet reports the centre of mass frame; this undoes that)."""
        return Pose(*self.client.getBasePositionAndOrientation(self.body)) * self._frame_in_com


@dataclass(frozen=True)
class BodyState:
    """A body's pose and velocity, enough to put a resting object back exactly."""

    pose: Pose
    linear_velocity: tuple[float, float, float]
    angular_velocity: tuple[float, float, float]


@dataclass(frozen=True)
class Rest:
    """How an object type comes to rest alone on the ground: its `state` there, the centre of its bounding box in
    its own frame (`centre_local`, where grasps aim) and its approach depth for the height it rests at (m)."""

    state: BodyState
    centre_local: tuple[float, float, float]
    approach_depth: float
    radius: float  # m: half the diagonal of its bounding box at rest, for pictures

    @property
    def pose(self) -> Pose:
        return self.state.pose

    @property
    def centre(self) -> tuple[float, float, float]:
        """The grasp aim point in the world, with the object at rest."""
        return (self.state.pose * Pose(self.centre_local)).position


# A found rest (rest_rpy null): after settle_duration the object steps on until it moves slower than these for
# REST_STEADY seconds, for at most REST_CAP seconds (an object that rolls on is taken where the cap finds it).
REST_SPEED = 1e-3  # m/s
REST_SPIN = 1e-2  # rad/s
REST_STEADY = 0.1  # s
REST_CAP = 10.0  # s


def settle(client: BulletClient, physics: PhysicsSettings, kind: ObjectType) -> Rest:
    """Load a body of `kind` into a built ground, drop it onto the plane from just above it in its drop orientation
    and let it come to rest; returns how it rests."""
    obj = ObjectInstance.load(kind, client, Pose((0.0, 0.0, 0.0), kind.drop_orientation()))
    body = obj.body
    anchor_friction(client, physics, body)
    lowest = client.getAABB(body)[0][2]
    frame = obj.frame()
    obj.place(Pose((0.0, 0.0, frame.position[2] - lowest + 0.002), frame.orientation))
    for _ in range(max(1, round(physics.settle_duration / physics.time_step))):
        client.stepSimulation()
    if kind.rest_rpy is None:
        steady, needed = 0, max(1, round(REST_STEADY / physics.time_step))
        for _ in range(round(REST_CAP / physics.time_step)):
            linear, angular = client.getBaseVelocity(body)
            steady = steady + 1 if math.hypot(*linear) < REST_SPEED and math.hypot(*angular) < REST_SPIN else 0
            if steady >= needed:
                break
            client.stepSimulation()
    low, high = client.getAABB(body)
    depth = kind.approach_depth_at(high[2] - low[2])
    linear, angular = client.getBaseVelocity(body)
    pose = obj.frame()
    centre = tuple((a + b) / 2.0 for a, b in zip(low, high))
    radius = math.dist(low, high) / 2.0
    return Rest(BodyState(pose, tuple(linear), tuple(angular)), (pose.inverse() * Pose(centre)).position, depth, radius)


def rest_alone(physics: PhysicsSettings, kind: ObjectType) -> Rest:
    """How `kind` rests, found in a world of its own, exactly as every world it is loaded in finds it."""
    client = connect()
    try:
        client.setAdditionalSearchPath(pybullet_data.getDataPath())
        build_ground(client, physics)
        return settle(client, physics, kind)
    finally:
        client.disconnect()


def rest_orientation(physics: PhysicsSettings, kind: ObjectType) -> tuple[float, float, float]:
    """The roll, pitch and yaw (rad) the object rests in: its `rest_rpy`, or where a world of its own finds it
    settling, as every world of the scene does."""
    return kind.rest_rpy if kind.rest_rpy is not None else rest_alone(physics, kind).pose.rpy

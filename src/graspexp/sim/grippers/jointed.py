"""Hands whose fingers are driven joint by joint (`JointedHand`, what every gripper type shares) and the
parameters every hand type takes.

PyBullet ignores URDF mimic joints, so every finger joint is commanded here. Each gripper declares its
tool-centre point (TCP) in its base link frame, and its `HandGeometry`, what a sampler needs to know of the hand.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import pybullet as pb
from pybullet_utils.bullet_client import BulletClient

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.sim.grippers.hand import Hand, HandGeometry
from graspexp.sim.physics import LateralFriction, SpinningFriction
from graspexp.sim.pose import Pose

# What a hand's parameters mean and accept, for every gripper type's Parameters below.
TcpXyz = Annotated[tuple[float, float, float], Spec("the TCP in the base link frame", "m")]
TcpRpy = Annotated[tuple[float, float, float], Spec("the TCP's orientation there, z along the approach", "rad")]
FingerJoints = Annotated[Mapping[str, tuple[float, float]], Spec("each driven joint: [open, closed]", "rad or m")]
FingerForce = Annotated[float, Spec("motor force limit per finger joint", "N m or N", gt=0)]
FingerSpeed = Annotated[float, Spec("motor velocity limit", "rad/s or m/s", gt=0)]
BaseForce = Annotated[float, Spec("force limit of the constraint that carries the hand", "N", gt=0)]
MaxOpening = Annotated[float, Spec("distance between the pads fully open (for samplers)", "m", gt=0)]
FingerDepth = Annotated[float, Spec("how far the pads reach back along the approach from their tips: the "
                                    "contact region's length (for samplers)", "m", gt=0)]
ClosingAxis = Annotated[tuple[float, float, float] | None, Spec(
    "unit vector in the TCP frame along which the fingers close; null: no single axis (for samplers)",
    allowed="a unit vector [x, y, z] or null")]
ContactStiffness = Annotated[float | None, Spec(
    "stiffness of the fingers' contacts (the links the finger joints move): soft pads; null: Bullet's rigid "
    "contacts (set with contact_damping)", "N/m", gt=0)]
ContactDamping = Annotated[float | None, Spec(
    "damping of the fingers' contacts; null: Bullet's rigid contacts (set with contact_stiffness)", "N s/m", gt=0)]
CoupleFingers = Annotated[bool, Spec("the two finger joints move as one, as a single motor drives a real parallel "
                                     "jaw (a gear constraint between them)")]


@dataclass(frozen=True, kw_only=True)
class HandParameters:
    """The parameters every gripper type takes, declared once: a type's own `Parameters` subclass this and add
    theirs (the registry, the config schema and the reference read the fields, graspexp.core.settings)."""

    spinning_friction: SpinningFriction = 0.1
    contact_stiffness: ContactStiffness = None
    contact_damping: ContactDamping = None
    base_force: BaseForce = 100.0
    couple_fingers: CoupleFingers = False


@dataclass(frozen=True, kw_only=True)
class ModelHandParameters(HandParameters):
    """A hand from a model file (URDF or SDF): its TCP, driven joints, motors and geometry, given, not derived."""

    tcp_xyz: TcpXyz
    tcp_rpy: TcpRpy
    finger_joints: FingerJoints
    finger_force: FingerForce
    finger_speed: FingerSpeed
    max_opening: MaxOpening
    finger_depth: FingerDepth
    closing_axis: ClosingAxis
    lateral_friction: LateralFriction = 1.0

    def hand(self, model: Path, name: str) -> dict[str, Any]:
        """JointedHand's keywords for the checked, loadable `model`."""
        return dict(model=model, name=name, tcp_xyz=self.tcp_xyz, tcp_rpy=self.tcp_rpy,
                    finger_joints=driven_joints(self.finger_joints), finger_force=self.finger_force,
                    finger_speed=self.finger_speed, base_force=self.base_force,
                    geometry=HandGeometry.checked(self.max_opening, self.finger_depth, self.closing_axis),
                    surfaces=Surfaces.checked(self.lateral_friction, self.spinning_friction, self.contact_stiffness,
                                              self.contact_damping), couple_fingers=self.couple_fingers)


@dataclass(frozen=True)
class Surfaces:
    """The changeDynamics keywords of a hand's links: `every` link's friction, and the soft-pad contact of the
    `fingers` (the links the finger joints move; empty for Bullet's rigid contacts). The palm stays rigid, as
    a real hand's does: only its pads are rubber."""

    every: Mapping[str, float]
    fingers: Mapping[str, float]

    @classmethod
    def checked(cls, lateral_friction: float, spinning_friction: float, contact_stiffness: float | None,
                contact_damping: float | None) -> Surfaces:
        """Soft contacts need both a stiffness and a damping (Bullet takes them together); unset, no keyword is
        passed and Bullet's rigid contacts stay exactly as they were."""
        if (contact_stiffness is None) != (contact_damping is None):
            key, value = ("gripper.contact_damping", contact_damping) if contact_damping is None else \
                ("gripper.contact_stiffness", contact_stiffness)
            raise ConfigError(key, value, "a positive number when the other of contact_stiffness and "
                              "contact_damping is set (Bullet takes the two together), or both null")
        soft = {} if contact_stiffness is None else \
            dict(contactStiffness=float(contact_stiffness), contactDamping=float(contact_damping))
        return cls(dict(lateralFriction=float(lateral_friction), spinningFriction=float(spinning_friction)), soft)


class JointedHand(Hand):
    """A hand whose fingers are driven joint by joint, what every gripper type shares: a gripper type checks or
    generates its model file and calls this constructor; a model that is not a URDF overrides `_load_body` (as
    SdfGripper does). Its carrier (graspexp.sim.carriers) moves its base."""

    def __init__(self, *, model: Path, name: str, tcp_xyz: tuple[float, ...], tcp_rpy: tuple[float, ...],
                 finger_joints: dict[str, tuple[float, float]], finger_force: float, finger_speed: float,
                 base_force: float, geometry: HandGeometry, surfaces: Surfaces, couple_fingers: bool = False) -> None:
        """For a gripper type's constructor, once its `model` file is checked and loadable: the parameters are the
        URDF hand's (UrdfGripper), with `finger_joints` as plain floats and the `geometry` and `surfaces` checked."""
        if couple_fingers and len(finger_joints) != 2:
            raise ConfigError("gripper.couple_fingers", True, "true only for a hand with two driven finger joints",
                              f"this one drives {len(finger_joints)}")
        self.model = model
        self.coupled = bool(couple_fingers)
        self.name = name
        self.geometry = geometry
        self.tcp_in_link = Pose.from_xyz_rpy(tcp_xyz, tcp_rpy)
        self.finger_joints = finger_joints
        self.finger_force = float(finger_force)
        self.finger_speed = float(finger_speed)
        self.base_force = float(base_force)
        self.surfaces = surfaces
        self.client: BulletClient | None = None
        self.body = -1
        self._joint_ids: list[int] = []
        self._finger_links: frozenset[int] = frozenset()
        self._tcp_in_com = self.tcp_in_link
        self._com_in_tcp = self.tcp_in_link.inverse()  # cached: the constraint target needs it every step

    # -- loading -------------------------------------------------------------------------------
    def load(self, client: BulletClient, tcp: Pose) -> int:
        """Nothing holds it yet: its carrier does (graspexp.sim.carriers)."""
        self.client = client
        link = tcp * self.tcp_in_link.inverse()
        self.body = self._load_body(client, link)
        joints = {client.getJointInfo(self.body, j)[1].decode(): j for j in range(client.getNumJoints(self.body))}
        self._joint_ids = [joints[name] for name in self.finger_joints]  # validation checked them against the URDF
        self._finger_links = frozenset(moved_links(client, self.body, self._joint_ids))
        for link_index in range(-1, client.getNumJoints(self.body)):
            client.changeDynamics(self.body, link_index, **self.surfaces.every,
                                  **(self.surfaces.fingers if link_index in self._finger_links else {}))
        info = client.getDynamicsInfo(self.body, -1)
        com_in_link = Pose(tuple(info[3]), tuple(info[4]))
        self._tcp_in_com = com_in_link.inverse() * self.tcp_in_link
        self._com_in_tcp = self._tcp_in_com.inverse()
        self.open_fingers()
        if self.coupled:
            self._couple()
        return self.body

    def _couple(self) -> None:
        """A gear constraint that keeps the two finger joints' closing speeds equal (the ratio follows from
        their open-to-closed ranges, so fingers closing with +q and with -q couple alike); its force limit is
        the motors', so a blocked finger holds the other back as a single motor would."""
        (first, (open_a, closed_a)), (second, (open_b, closed_b)) = zip(self._joint_ids, self.finger_joints.values())
        gear = self.client.createConstraint(self.body, first, self.body, second, pb.JOINT_GEAR, [1, 0, 0],
                                            [0, 0, 0], [0, 0, 0])
        self.client.changeConstraint(gear, gearRatio=-(closed_b - open_b) / (closed_a - open_a),
                                     maxForce=self.finger_force)

    def _load_body(self, client: BulletClient, link: Pose) -> int:
        """The hand's body, its base link frame at `link`."""
        return client.loadURDF(str(self.model), link.position, link.orientation)

    def open_fingers(self) -> None:
        for joint, (opened, _) in zip(self._joint_ids, self.finger_joints.values()):
            self.client.resetJointState(self.body, joint, opened, 0.0)

    # -- state ---------------------------------------------------------------------------------
    @property
    def joint_ids(self) -> tuple[int, ...]:
        """The loaded body's indices of the driven finger joints, in `finger_joints` order."""
        return tuple(self._joint_ids)

    @property
    def finger_links(self) -> frozenset[int]:
        return self._finger_links

    @property
    def com_in_tcp(self) -> Pose:
        return self._com_in_tcp

    def tcp_pose(self) -> Pose:
        return Pose(*self.client.getBasePositionAndOrientation(self.body)) * self._tcp_in_com

    # -- commands ------------------------------------------------------------------------------
    def command_fingers(self, closed: bool) -> None:
        for joint, positions in zip(self._joint_ids, self.finger_joints.values()):
            self.client.setJointMotorControl2(
                self.body,
                joint,
                pb.POSITION_CONTROL,
                targetPosition=positions[1] if closed else positions[0],
                force=self.finger_force,
                maxVelocity=self.finger_speed,
            )


def moved_links(client: BulletClient, body: int, joints: list[int]) -> set[int]:
    """The links of `body` that `joints` move: each joint's child link (PyBullet numbers it as the joint) and
    every link below it."""
    parents = {link: client.getJointInfo(body, link)[16] for link in range(client.getNumJoints(body))}

    def moved(link: int) -> bool:
        while link >= 0 and link not in joints:
            link = parents[link]
        return link >= 0

    return {link for link in parents if moved(link)}


def driven_joints(finger_joints: Mapping[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    """Joint name -> (open, closed) as plain floats."""
    return {str(k): (float(v[0]), float(v[1])) for k, v in finger_joints.items()}


"""What a hand is to the world, the trial and the samplers, whatever its type: the one interface a gripper type
implements (graspexp.sim.grippers.jointed.JointedHand implements it for every type registered now). How the hand
is moved is its carrier's (graspexp.sim.carriers).

Poses are of the tool-centre point (TCP): the point between the fingertips, with its z axis along the approach
direction, so a pose means the same thing for every hand.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path

from pybullet_utils.bullet_client import BulletClient

from graspexp.core.errors import ConfigError
from graspexp.sim.pose import Pose


@dataclass(frozen=True)
class HandGeometry:
    """What a grasp sampler needs of a hand: `max_opening` (m) between the pads fully open, `finger_depth` (m)
    that the pads reach back along the approach from their tips, and `closing_axis`, the unit vector in the
    TCP frame along which the fingers close (None for a hand without one, such as the three-finger hand)."""

    max_opening: float
    finger_depth: float
    closing_axis: tuple[float, float, float] | None

    @classmethod
    def checked(cls, max_opening: float, finger_depth: float,
                closing_axis: tuple[float, float, float] | None) -> HandGeometry:
        if closing_axis is not None and abs(math.hypot(*closing_axis) - 1.0) > 1e-6:
            raise ConfigError("gripper.closing_axis", list(closing_axis), "a unit vector [x, y, z] or null")
        axis = None if closing_axis is None else tuple(float(v) for v in closing_axis)
        return cls(float(max_opening), float(finger_depth), axis)


class Hand(ABC):
    """A hand in a PyBullet world, apart from what carries it (graspexp.sim.carriers): built once per job from its
    config, each world loads a copy of its own (a loaded hand holds that world's client and body), its carrier puts
    and moves it, the trial opens and closes its fingers and reads its TCP; samplers read its
    `geometry`; runs and datasets call it by its `name`, and the job keeps the file it `generated`, if any. Its
    `finger_links` are the links its finger joints move: what counts as its fingers touching something."""

    name: str
    geometry: HandGeometry
    generated: Path | None = None
    base_force: float  # N: the force a constraint-carried base may hold it with (the floating carrier's)
    client: BulletClient | None
    body: int  # the loaded body's id (-1 before `load`)

    @abstractmethod
    def load(self, client: BulletClient, tcp: Pose) -> int:
        """Load the hand into `client`, open, with its TCP at `tcp` and nothing holding it yet; returns its body."""

    @abstractmethod
    def open_fingers(self) -> None:
        """Put the finger joints at their open positions, at rest (no motion: where a trial starts)."""

    @abstractmethod
    def command_fingers(self, closed: bool) -> None:
        """Drive the fingers open or closed."""

    @abstractmethod
    def tcp_pose(self) -> Pose:
        """Where the TCP is now (it lags the target under load)."""

    @property
    @abstractmethod
    def com_in_tcp(self) -> Pose:
        """The frame PyBullet moves the loaded body's base by (its centre of mass frame), in the TCP's."""

    @property
    @abstractmethod
    def joint_ids(self) -> tuple[int, ...]:
        """The loaded body's indices of the driven finger joints."""

    @property
    @abstractmethod
    def finger_links(self) -> frozenset[int]:
        """The loaded body's links that the finger joints move."""

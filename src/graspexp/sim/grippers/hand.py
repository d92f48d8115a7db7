"""What a hand is to the world, the trial and the samplers, whatever its type: the one interface a gripper type
implements (graspexp.sim.grippers.base.FloatingHand implements it for every type registered now).

Poses are of the tool-centre point (TCP): the point between the fingertips, with its z axis along the approach
direction, so a pose means the same thing for every hand.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from pybullet_utils.bullet_client import BulletClient

from graspexp.core.errors import ConfigError
from graspexp.sim.motion import Motion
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
    """A hand in a PyBullet world. The world loads it once and places it before every trial; the trial plans
    and follows motions of its TCP and opens and closes its fingers; samplers read its `geometry`; runs and
    datasets call it by its `name`, and the job keeps the file it `generated`, if any, with the run."""

    name: str
    geometry: HandGeometry
    generated: Path | None = None
    body: int  # the loaded body's id (-1 before `load`)

    @abstractmethod
    def load(self, client: BulletClient, tcp: Pose) -> int:
        """Load the hand into `client`, open, with its TCP at `tcp` and nothing holding it yet; returns its body."""

    @abstractmethod
    def place(self, tcp: Pose) -> None:
        """Put the loaded hand at rest, open, with its TCP at `tcp`, held there."""

    @abstractmethod
    def release(self) -> None:
        """Stop holding the hand, if it is held: it then falls freely."""

    @property
    @abstractmethod
    def joint_ids(self) -> tuple[int, ...]:
        """The loaded body's indices of the driven finger joints."""

    @abstractmethod
    def tcp_pose(self) -> Pose:
        """Where the TCP is now (it lags the target under load)."""

    @property
    @abstractmethod
    def target(self) -> Pose:
        """Where the hand is taking the TCP."""

    @abstractmethod
    def set_target(self, tcp: Pose) -> None:
        """Drive the TCP to one pose: the start, a guarded stop, a shake step (motions use follow())."""

    @abstractmethod
    def command_fingers(self, closed: bool) -> None:
        """Drive the fingers open or closed."""

    @abstractmethod
    def plan_motion(self, goal: Pose, max_speed: float, max_angular_speed: float, time_step: float,
                    ramp: float = 0.0) -> Motion:
        """A motion of the TCP from the current target to `goal` at bounded speeds (m/s, rad/s), one target per
        step of `time_step` (s), the speed ramping up and down over `ramp` (s) at each end."""

    @abstractmethod
    def follow(self, motion: Motion, first: int = 1) -> Iterator[int]:
        """Drive the hand along `motion` from its step `first`, yielding the step number after each target is set
        (the caller steps the world)."""

    @abstractmethod
    def clearance(self, motion: Motion, step: int, bodies: tuple[int, ...], within: float) -> float:
        """The open hand's distance (m) to the nearest of `bodies` at `motion`'s target of `step`, without
        simulating; `within` when none is nearer. It leaves the hand there: reset the world after."""

    @abstractmethod
    def skip_to(self, motion: Motion, step: int, time_step: float) -> None:
        """Put the hand where following `motion` at constant speed up to `step` leaves it, without simulating the
        way. Only for a step at cruise speed of a motion that does not turn."""

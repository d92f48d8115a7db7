"""What carries a hand and how it is moved, apart from the hand's fingers (graspexp.sim.grippers): the trial plans
and follows motions of the TCP through its carrier. `FloatingBase`, today's only one, holds the hand's free base in a
fixed constraint whose target moves at a bounded speed (motions planned by graspexp.sim.motion); an arm would be
another carrier, the hand and the trial the same.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator

import pybullet as pb

from graspexp.sim.grippers.hand import Hand
from graspexp.sim.motion import Motion, plan_motion
from graspexp.sim.pose import Pose


class Carrier(ABC):
    """Puts a loaded hand where a trial starts, holds it, and moves its TCP along planned motions."""

    hand: Hand

    @abstractmethod
    def place(self, tcp: Pose) -> None:
        """Put the hand at rest, open, with its TCP at `tcp`, held there."""

    @abstractmethod
    def release(self) -> None:
        """Stop holding the hand, if it is held: it then falls freely."""

    @property
    @abstractmethod
    def target(self) -> Pose:
        """Where the carrier is taking the TCP."""

    @abstractmethod
    def set_target(self, tcp: Pose) -> None:
        """Drive the TCP to one pose: the start, a guarded stop, a shake step (motions use follow())."""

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


class FloatingBase(Carrier):
    """A hand on a free base: a fixed constraint of the hand's `base_force` carries it, its target moving at a
    bounded speed."""

    def __init__(self, hand: Hand) -> None:
        self.hand = hand
        self._constraint = -1
        self._target = Pose((0.0, 0.0, 0.0))
        self._following: Motion | None = None  # the motion being followed, and how far
        self._driven = 0

    def place(self, tcp: Pose) -> None:
        """With a new base constraint."""
        hand = self.hand
        c = hand.client
        self.release()
        com = tcp * hand.com_in_tcp
        c.resetBasePositionAndOrientation(hand.body, com.position, com.orientation)
        c.resetBaseVelocity(hand.body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        hand.open_fingers()
        self._constraint = c.createConstraint(
            hand.body, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], com.position, childFrameOrientation=com.orientation
        )
        self.set_target(tcp)
        hand.command_fingers(closed=False)

    def release(self) -> None:
        """Remove the base constraint, if there is one."""
        if self._constraint >= 0:
            self.hand.client.removeConstraint(self._constraint)
            self._constraint = -1

    @property
    def target(self) -> Pose:
        """The last target set, or the last step of a motion driven (so it is right however a motion ended: at its
        goal, stopped on the ground or cut short by a slip)."""
        if self._following is not None:
            return self._following.tcp_at(self._driven)
        return self._target

    def set_target(self, tcp: Pose) -> None:
        self._target, self._following = tcp, None
        com = tcp * self.hand.com_in_tcp
        self.hand.client.changeConstraint(
            self._constraint, com.position, jointChildFrameOrientation=com.orientation, maxForce=self.hand.base_force
        )

    def plan_motion(self, goal: Pose, max_speed: float, max_angular_speed: float, time_step: float,
                    ramp: float = 0.0) -> Motion:
        """A bounded-speed motion from the current target to `goal` (graspexp.sim.motion.plan_motion)."""
        return plan_motion(self.target, goal, self.hand.com_in_tcp, max_speed, max_angular_speed, time_step, ramp)

    def follow(self, motion: Motion, first: int = 1) -> Iterator[int]:
        """`target` follows along: the motion's goal once it is followed to the end."""
        change, constraint, force = self.hand.client.changeConstraint, self._constraint, self.hand.base_force
        targets = zip(motion.com_positions[first - 1:], motion.com_orientations[first - 1:])
        for step, (position, orientation) in enumerate(targets, start=first):
            change(constraint, position, jointChildFrameOrientation=orientation, maxForce=force)
            self._following, self._driven = motion, step
            yield step

    def clearance(self, motion: Motion, step: int, bodies: tuple[int, ...], within: float) -> float:
        """With its base put at the step's target."""
        c, body = self.hand.client, self.hand.body
        c.resetBasePositionAndOrientation(body, motion.com_positions[step - 1], motion.com_orientations[step - 1])
        return min((point[8] for other in bodies for point in c.getClosestPoints(body, other, within)),
                   default=within)

    def skip_to(self, motion: Motion, step: int, time_step: float) -> None:
        """The constraint at that step's target, the base behind it and moving with it (Motion.cruising_base), the
        fingers open and still."""
        hand = self.hand
        c = hand.client
        position, velocity = motion.cruising_base(step, time_step)
        orientation = motion.com_orientations[step - 1]
        c.resetBasePositionAndOrientation(hand.body, position, orientation)
        c.resetBaseVelocity(hand.body, velocity, (0.0, 0.0, 0.0))
        hand.open_fingers()
        c.changeConstraint(self._constraint, motion.com_positions[step - 1], jointChildFrameOrientation=orientation,
                           maxForce=hand.base_force)
        self._following, self._driven = motion, step

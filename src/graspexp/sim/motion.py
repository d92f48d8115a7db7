"""Motion planning for a hand carried by a constraint: bounded-speed moves, planned in numpy for every step at once,
so that following one costs one PyBullet call per step.

A motion is planned for the hand's centre of mass frame (where the constraint holds its base) from the TCP targets;
the hand (graspexp.sim.grippers) drives its constraint along it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from graspexp.core.geometry import angle_between, compose_many, slerp
from graspexp.sim.pose import Pose

# Bullet removes ERP = 0.2 of a constraint's position error per step, so a hand carried at constant speed settles
# (1 - 0.2) / 0.2 = 4 steps of travel behind its target (measured: 4.000 to 1e-3 for both hands, any direction).
CRUISE_LAG_STEPS = 4.0


@dataclass(frozen=True)
class Motion:
    """A planned motion: per step, the TCP target and where the constraint puts the hand's base for it
    (its centre of mass frame), positions and x, y, z, w orientations; and the TCP pose it ends at."""

    tcp_positions: np.ndarray
    tcp_orientations: np.ndarray
    com_positions: list[list[float]]
    com_orientations: list[list[float]]
    goal: Pose

    def tcp_at(self, step: int) -> Pose:
        """The TCP target of `step` (1 to the motion's length; the last is the goal itself)."""
        if step == len(self.com_positions):
            return self.goal
        return Pose(tuple(self.tcp_positions[step - 1].tolist()), tuple(self.tcp_orientations[step - 1].tolist()))

    def cruising_base(self, step: int, time_step: float) -> tuple[list[float], list[float]]:
        """Where following this motion at constant speed up to `step` leaves the hand's base, `CRUISE_LAG_STEPS` of
        travel behind that step's target, and its velocity (m/s). Only for a step at cruise speed of a motion that
        does not turn."""
        target = np.asarray(self.com_positions[step - 1])
        travel = target - np.asarray(self.com_positions[step - 2])
        return (target - CRUISE_LAG_STEPS * travel).tolist(), (travel / time_step).tolist()


def plan_motion(start: Pose, goal: Pose, com_in_tcp: Pose, max_speed: float, max_angular_speed: float,
                time_step: float, ramp: float = 0.0) -> Motion:
    """A bounded-speed motion (m/s, rad/s) of the TCP from `start` to `goal`, one constraint target per step for
    the base frame `com_in_tcp` puts relative to the TCP. With `ramp` > 0 (s) the speed rises and falls linearly
    over that time at each end instead of jumping: a hand that starts a lift at full speed jerks the object in its
    grasp."""
    distance = math.dist(start.position, goal.position)
    angle = angle_between(start.orientation, goal.orientation)
    cruise = max(distance / max_speed, angle / max_angular_speed)
    fractions = trapezoid(cruise, ramp, time_step)
    begin = np.asarray(start.position)
    positions = begin + fractions[:, None] * (np.asarray(goal.position) - begin)
    orientations = slerp(start.orientation, goal.orientation, fractions)
    com_positions, com_orientations = compose_many(positions, orientations, com_in_tcp.position,
                                                   com_in_tcp.orientation)
    return Motion(positions, orientations, com_positions.tolist(), com_orientations.tolist(), goal)


def trapezoid(cruise: float, ramp: float, time_step: float) -> np.ndarray:
    """Fractions of a motion, one per step, ending at 1: a move of `cruise` seconds at full speed, with the
    speed ramping linearly from and to rest over `ramp` seconds at each end (the move then takes
    `cruise + ramp`). A move too short to reach full speed accelerates the same way for half of it and
    slows down for the other half (a triangle of 2 sqrt(cruise * ramp) seconds)."""
    triangle = 0.0 < cruise < ramp
    total = 2.0 * math.sqrt(cruise * ramp) if triangle else cruise + ramp
    steps = max(1, math.ceil(total / time_step))
    if ramp <= 0.0 or cruise <= 0.0:
        return np.arange(1, steps + 1) / steps
    t = np.arange(1, steps + 1) * (total / steps)
    if triangle:
        return np.where(t < total / 2, 2.0 * (t / total) ** 2, 1.0 - 2.0 * ((total - t) / total) ** 2)
    speed = 1.0 / cruise
    return np.where(t < ramp, 0.5 * speed * t**2 / ramp,
                    np.where(t > total - ramp, 1.0 - 0.5 * speed * (total - t) ** 2 / ramp, speed * (t - ramp / 2)))

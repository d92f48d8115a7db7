"""One grasp trial: approach, close, lift, hold; labelled by what happened to the object."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from graspexp.geometry import Pose
from graspexp.samplers import GraspCandidate
from graspexp.world import World


@dataclass(frozen=True)
class GraspProtocol:
    """How a grasp is executed and judged. Lengths in m, speeds in m/s and rad/s, durations in s.

    `approach_depth` is where the TCP stops along the approach, measured past the object centre
    (negative: short of it). The report's success rule is `max_distance` between TCP and object during
    the hold; the object must also be off the ground.
    """

    approach_depth: float = -0.01
    approach_speed: float = 0.15
    lift_speed: float = 0.2
    angular_speed: float = 1.0
    close_duration: float = 0.6
    lift_height: float = 0.35
    hold_duration: float = 3.0
    max_distance: float = 0.35
    check_interval: float = 0.1


class GraspOutcome(str, Enum):
    SUCCESS = "success"
    NO_CONTACT = "no_contact"
    SLIPPED = "slipped"
    DROPPED = "dropped"


@dataclass(frozen=True)
class TrialResult:
    """What a trial measured. `grasp_in_object` is the TCP in the object frame when closing began."""

    grasp_in_object: Pose
    outcome: GraspOutcome
    finger_contacts: int
    object_lift: float
    object_pose: Pose

    @property
    def success(self) -> bool:
        return self.outcome is GraspOutcome.SUCCESS


def run_trial(world: World, candidate: GraspCandidate, protocol: GraspProtocol) -> TrialResult:
    """Execute one grasp from a freshly reset world, so the result depends only on the candidate."""
    direction = np.asarray(candidate.direction)
    centre = np.asarray(world.object_centre)
    grasp = Pose(tuple(centre + protocol.approach_depth * direction), candidate.orientation)
    start = Pose(tuple(centre - candidate.distance * direction), candidate.orientation)
    world.reset(start)
    gripper, dt = world.gripper, world.physics.time_step

    _follow(world, gripper.plan_motion(grasp, protocol.approach_speed, protocol.angular_speed, dt))
    grasp_in_object = world.object.frame(world.client).inverse() * gripper.tcp_pose()

    gripper.command_fingers(closed=True)
    for _ in range(_steps(protocol.close_duration, dt)):
        world.step()
    if _finger_contacts(world) == 0:
        return _result(world, grasp_in_object, GraspOutcome.NO_CONTACT)

    lifted = Pose((grasp.position[0], grasp.position[1], protocol.lift_height), grasp.orientation)
    _follow(world, gripper.plan_motion(lifted, protocol.lift_speed, protocol.angular_speed, dt))
    if not _holding(world, protocol):
        return _result(world, grasp_in_object, GraspOutcome.SLIPPED)

    check_every = max(1, _steps(protocol.check_interval, dt))
    hold_steps = _steps(protocol.hold_duration, dt)
    for step in range(1, hold_steps + 1):
        world.step()
        if (step % check_every == 0 or step == hold_steps) and not _holding(world, protocol):
            return _result(world, grasp_in_object, GraspOutcome.DROPPED)
    return _result(world, grasp_in_object, GraspOutcome.SUCCESS)


def _result(world: World, grasp_in_object: Pose, outcome: GraspOutcome) -> TrialResult:
    frame = world.object.frame(world.client)
    lift = frame.position[2] - world.rest_pose.position[2]
    return TrialResult(grasp_in_object, outcome, _finger_contacts(world), lift, frame)


def _steps(duration: float, dt: float) -> int:
    return max(1, round(duration / dt))


def _follow(world: World, targets: list[Pose]) -> None:
    for target in targets:
        world.gripper.set_target(target)
        world.step()


def _holding(world: World, protocol: GraspProtocol) -> bool:
    """The report's rule (TCP-object distance under the bound) and the object touches no ground."""
    c = world.client
    position = c.getBasePositionAndOrientation(world.object.body)[0]
    near = math.dist(position, world.gripper.tcp_pose().position) < protocol.max_distance
    return near and not c.getContactPoints(world.object.body, world.plane)


def _finger_contacts(world: World) -> int:
    """Number of gripper links touching the object."""
    points = world.client.getContactPoints(world.gripper.body, world.object.body)
    return len({point[3] for point in points})

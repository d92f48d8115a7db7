"""One grasp trial: approach, close, lift, hold (and optionally shake); labelled by what happened."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated

import numpy as np

from graspexp.core.settings import Spec
from graspexp.dataset import GraspOutcome
from graspexp.sim.motion import Motion
from graspexp.sim.pose import Pose
from graspexp.sim.samplers import GraspCandidate
from graspexp.sim.world import World

STEP = "sim.time_step"  # durations shorter than one step would silently become one step


@dataclass(frozen=True)
class GraspProtocol:
    """How a grasp is executed and judged. Lengths in m, speeds in m/s and rad/s, durations in s.

    `approach_depth` is where the TCP stops along the approach, measured past the object centre
    (negative: short of it); None takes the object's own `approach_depth`. The report's success rule is `max_distance` between TCP and object during
    the hold; the object must also be off the ground, and with `min_contacts` > 0 at least that many
    gripper links must touch it at the end. A `shake_duration` > 0 shakes the hand after the hold:
    a vertical oscillation of `shake_amplitude` and a twist of `shake_angle` (rad) about the approach
    axis, both at `shake_frequency` (Hz). With `stop_at_ground` the approach halts where the hand
    touches the ground; a `collision` is the object pushed more than `collision_displacement` or the
    hand pressed into the ground deeper than `collision_depth` before closing.

    Two shortcuts save simulation steps (measured against the full protocol in docs/results.md):
    `quiescent_hold` ends the hold once the object has stayed within `quiescent_speed` x `quiescent_window` (m)
    and `quiescent_angular_speed` x `quiescent_window` (rad) of one pose in the hand for that window;
    `free_space_approach` puts the hand, unsimulated, where the approach would carry it at cruise speed up to
    the last step before it comes within `free_space_margin` of the object or the ground.
    """

    approach_depth: Annotated[float | None, Spec("where the TCP stops past the object centre (negative: short "
                                                 "of it); null: the object's own", "m")] = None
    approach_speed: Annotated[float, Spec("top speed of the approach", "m/s", gt=0)] = 0.15
    lift_speed: Annotated[float, Spec("top speed of the lift", "m/s", gt=0)] = 0.2
    angular_speed: Annotated[float, Spec("top turning speed of every motion", "rad/s", gt=0)] = 1.0
    ramp_duration: Annotated[float, Spec("time each motion speeds up from rest and slows down to it", "s",
                                         ge=0)] = 0.25
    close_duration: Annotated[float, Spec("time the fingers close", "s", ge=STEP)] = 0.6
    lift_height: Annotated[float, Spec("TCP height above the ground after the lift", "m", gt=0)] = 0.35
    hold_duration: Annotated[float, Spec("time the lifted object is held", "s", ge=STEP)] = 3.0
    max_distance: Annotated[float, Spec("the report's rule: the object stays this close to the TCP", "m",
                                        gt=0)] = 0.35
    check_interval: Annotated[float, Spec("time between hold checks; a drop ends the trial early", "s",
                                          ge=STEP)] = 0.1
    min_contacts: Annotated[int, Spec("gripper links that must touch the object at the end", ge=0)] = 0
    stop_at_ground: Annotated[bool, Spec("a guarded approach: halt where the hand touches the ground")] = True
    collision_displacement: Annotated[float, Spec("push of the object during the approach that is a collision",
                                                  "m", gt=0)] = 0.01
    collision_depth: Annotated[float, Spec("press of the hand into the ground that is a collision", "m",
                                           ge=0)] = 0.002
    shake_duration: Annotated[float, Spec("time of the shake after the hold (0: none)", "s", ge=0)] = 0.0
    shake_amplitude: Annotated[float, Spec("vertical amplitude of the shake", "m", ge=0)] = 0.03
    shake_angle: Annotated[float, Spec("twist amplitude about the approach axis", "rad", ge=0)] = 0.075
    shake_frequency: Annotated[float, Spec("frequency of the shake", "Hz", gt=0)] = 2.0
    max_object_speed: Annotated[float, Spec("faster means the simulation misbehaved (unstable)", "m/s",
                                            gt=0)] = 5.0
    max_penetration: Annotated[float, Spec("deeper contact means the same", "m", gt=0)] = 0.01
    quiescent_hold: Annotated[bool, Spec("end the hold once the object has been at rest relative to the hand for "
                                         "quiescent_window")] = True
    quiescent_window: Annotated[float, Spec("time the object must stay at rest in the hand to end the hold", "s",
                                            ge=STEP)] = 0.5
    quiescent_speed: Annotated[float, Spec("at rest: the object moves less than this times the window in the hand",
                                           "m/s", gt=0)] = 0.01
    quiescent_angular_speed: Annotated[float, Spec("... and turns less than this times the window", "rad/s",
                                                   gt=0)] = 0.2
    free_space_approach: Annotated[bool, Spec("move the hand through the free-space part of the approach without "
                                              "simulating it")] = False
    free_space_margin: Annotated[float, Spec("clearance to the object and the ground within which the approach is "
                                             "simulated", "m", gt=0)] = 0.02


@dataclass(frozen=True)
class TrialResult:
    """What a trial measured. `grasp_in_object`: the TCP in the object frame when closing began;
    `finger_contacts`: gripper links touching the object at the end (the count the labels use), `finger_link_contacts`
    those of them the finger joints move; `hold_displacement` (m): how far the object moved relative to the TCP
    during the hold; `object_pose`: the object's final frame."""

    grasp_in_object: Pose
    outcome: GraspOutcome
    finger_contacts: int
    finger_link_contacts: int
    object_lift: float
    hold_displacement: float
    object_pose: Pose

    @property
    def success(self) -> bool:
        return self.outcome is GraspOutcome.SUCCESS


class _Rest:
    """How many steps the object has stayed within `distance` (m) and `angle` (rad) of one pose in the hand: Bullet's
    test for a sleeping body (speeds under thresholds for a time) with the speeds taken from its motion over the
    window, not from its velocity, which in a grasp that chatters in place stays high while it goes nowhere."""

    def __init__(self, distance: float, angle: float) -> None:
        self.distance, self.min_cos = distance, math.cos(angle / 2.0)  # |q . q0| = cos(turn / 2)
        self.anchor: Pose | None = None
        self.steps = 0

    def update(self, pose: Pose) -> None:
        """The pose of this step; a pose outside the bounds of the anchor starts a new count from itself."""
        anchor = self.anchor
        if anchor is not None and math.dist(pose.position, anchor.position) <= self.distance and \
                abs(sum(a * b for a, b in zip(pose.orientation, anchor.orientation))) >= self.min_cos:
            self.steps += 1
        else:
            self.anchor, self.steps = pose, 0


class _Ended(Exception):
    """Raised inside a trial when its outcome is known, so later phases are skipped."""

    def __init__(self, outcome: GraspOutcome) -> None:
        self.outcome = outcome


def planned_grasp(world: World, candidate: GraspCandidate, protocol: GraspProtocol) -> tuple[Pose, Pose]:
    """Where the TCP starts and where the approach means to stop, in the world, before anything moves: the
    candidate's own depth past its aim point when it has one (a surface sampler's), else the protocol's or the
    object's past the centre."""
    direction = np.asarray(candidate.direction)
    aim = np.asarray(world.object_centre) + np.asarray(candidate.offset)
    depth = candidate.depth if candidate.depth is not None else \
        world.rest.approach_depth if protocol.approach_depth is None else protocol.approach_depth
    return (Pose(tuple(aim - candidate.distance * direction), candidate.orientation),
            Pose(tuple(aim + depth * direction), candidate.orientation))


def expected_grasp(world: World, candidate: GraspCandidate, protocol: GraspProtocol) -> Pose:
    """Where the TCP should be when closing, foreseen without simulating: the planned grasp, with a
    guarded approach backed off along its axis to where the open hand just touches the ground (the
    ground is flat, so the hand's lowest point rises linearly as it backs off), but not behind the start,
    where an approach that begins in the ground stops at once. Pushes are not foreseen."""
    start, grasp = planned_grasp(world, candidate, protocol)
    rise = -candidate.direction[2]  # height gained per metre backed off
    if not protocol.stop_at_ground or rise <= 0.0:
        return grasp
    world.reset(grasp)
    touching = world.client.getClosestPoints(world.gripper.body, world.plane, 0.0)
    depth = -min((point[8] for point in touching), default=0.0)
    back = min(depth / rise, math.dist(start.position, grasp.position))
    return Pose(tuple(np.asarray(grasp.position) - back * np.asarray(candidate.direction)), grasp.orientation)


def run_trial(world: World, candidate: GraspCandidate, protocol: GraspProtocol,
              observe: Callable[[str], None] | None = None) -> TrialResult:
    """Execute one grasp from a freshly reset world, so the result depends only on the candidate.
    `observe(phase)` is called after each of approach, close, lift and hold that the trial gets through
    (pictures of it; an observer that steps or moves nothing leaves every float as it is)."""
    start, grasp = planned_grasp(world, candidate, protocol)
    world.reset(start)
    trial = _Trial(world, protocol)
    notify = observe or (lambda phase: None)
    try:
        trial.approach(start, grasp)
        notify("approach")
        trial.close()
        notify("close")
        trial.lift(Pose((grasp.position[0], grasp.position[1], protocol.lift_height), grasp.orientation))
        notify("lift")
        trial.hold()
        notify("hold")
        trial.shake()
        trial.judge_contacts()
        outcome = GraspOutcome.SUCCESS
    except _Ended as ended:
        outcome = ended.outcome
    return trial.result(outcome)


class _Trial:
    """The phases of one trial over one world; each phase raises `_Ended` when the trial is decided."""

    def __init__(self, world: World, protocol: GraspProtocol) -> None:
        self.world, self.protocol = world, protocol
        self.client, self.gripper, self.carrier = world.client, world.gripper, world.carrier
        self.dt = world.physics.time_step
        self.check_every = max(1, round(protocol.check_interval / self.dt))
        self.grasp_in_object = Pose((math.nan,) * 3, (math.nan,) * 4)
        self.held_at: Pose | None = None
        self.hold_displacement = math.nan

    def _object_in_tcp(self) -> Pose:
        return self.gripper.tcp_pose().inverse() * self.world.object.frame()

    def _plan(self, goal: Pose, speed: float) -> Motion:
        return self.carrier.plan_motion(goal, speed, self.protocol.angular_speed, self.dt, self.protocol.ramp_duration)

    def _follow(self, motion: Motion, first: int = 1, guarded: bool = False, lost: GraspOutcome | None = None) -> None:
        """Follow a planned motion from its step `first`; a guarded move stops where the hand touches the ground,
        as a robot with a force-torque sensor would, instead of pressing into it. With `lost`, the
        object must stay held, checked every interval: the trial ends with that outcome when it is not."""
        for step in self.carrier.follow(motion, first):
            self.world.step()
            if guarded and self.client.getContactPoints(self.gripper.body, self.world.plane):
                self.carrier.set_target(self.gripper.tcp_pose())
                break
            if lost is not None and step % self.check_every == 0:
                self._check_stable()
                if not self.in_hand():  # the ground may still touch it early in the lift: not yet judged
                    raise _Ended(lost)
        self._check_stable()
        if lost is not None and not self.holding():
            raise _Ended(lost)

    def _check_stable(self) -> None:
        """End as `unstable` on NaN, a flung object or deep penetration anywhere."""
        c, body = self.client, self.world.object.body
        position = c.getBasePositionAndOrientation(body)[0]
        speed = math.hypot(*c.getBaseVelocity(body)[0])
        deepest = min((point[8] for point in c.getContactPoints()), default=0.0)
        if not all(map(math.isfinite, position)) or not math.isfinite(speed) or speed > self.protocol.max_object_speed \
                or deepest < -self.protocol.max_penetration:
            raise _Ended(GraspOutcome.UNSTABLE)

    def _free_steps(self, motion: Motion, translation: bool) -> int:
        """How many steps of `motion` need no simulation: those up to the last step at cruise speed before the first
        whose target brings the open hand within `free_space_margin` of the object or the ground (0: none, or not
        at cruise speed). Only a motion that does not turn is searched: every point of the hand then moves as the
        TCP does, so a clearance d leaves the next d - margin of travel free, and few poses are queried."""
        if not translation or len(motion.com_positions) < 2:
            return 0
        travelled = np.linalg.norm(motion.tcp_positions - motion.tcp_positions[0], axis=1)  # along its line
        per_step = np.diff(travelled)
        cruise = np.flatnonzero(per_step >= per_step.max() * (1.0 - 1e-9)) + 2  # step numbers at top speed
        margin, last = self.protocol.free_space_margin, int(cruise[-1])
        bodies, reach = (self.world.object.body, self.world.plane), float(travelled[-1]) + margin
        step = 1
        while step <= last:
            clearance = self.carrier.clearance(motion, step, bodies, reach)
            if clearance < margin:
                break
            step = int(np.searchsorted(travelled, travelled[step - 1] + clearance - margin, side="right")) + 1
        free = min(step - 1, last)
        return free if free >= cruise[0] else 0

    def approach(self, start: Pose, grasp: Pose) -> None:
        """From `start` (where the world was reset) to `grasp`; with `free_space_approach` the hand is put, not
        simulated, where it would be at the last step from which nothing can touch it."""
        motion = self._plan(grasp, self.protocol.approach_speed)
        skipped = 0
        if self.protocol.free_space_approach:
            skipped = self._free_steps(motion, start.orientation == grasp.orientation)
            self.world.reset(start)  # the search moved the hand about: nothing of it stays behind
            if skipped:
                self.carrier.skip_to(motion, skipped, self.dt)
        self._follow(motion, skipped + 1, guarded=self.protocol.stop_at_ground)
        frame = self.world.object.frame()
        self.grasp_in_object = frame.inverse() * self.gripper.tcp_pose()
        pushed = math.dist(frame.position, self.world.rest_pose.position)
        pressed = min((point[8] for point in self.client.getContactPoints(self.gripper.body, self.world.plane)), default=0.0)
        if pushed > self.protocol.collision_displacement or pressed < -self.protocol.collision_depth:
            raise _Ended(GraspOutcome.COLLISION)

    def close(self) -> None:
        self.gripper.command_fingers(closed=True)
        for _ in range(max(1, round(self.protocol.close_duration / self.dt))):
            self.world.step()
        self._check_stable()
        if self.finger_contacts() == 0:
            raise _Ended(GraspOutcome.NO_CONTACT)

    def lift(self, lifted: Pose) -> None:
        self._follow(self._plan(lifted, self.protocol.lift_speed), lost=GraspOutcome.SLIPPED)

    def hold(self) -> None:
        self.held_at = self._object_in_tcp()
        self._hold_for(self.protocol.hold_duration, quiescent=self.protocol.quiescent_hold)

    def shake(self) -> None:
        p = self.protocol
        if p.shake_duration <= 0:
            return
        centre = self.carrier.target
        omega = 2.0 * math.pi * p.shake_frequency

        def target(t: float) -> Pose:
            s = math.sin(omega * t)
            bob = Pose((0.0, 0.0, p.shake_amplitude * s))  # vertical, in the world frame
            turn = Pose.from_xyz_rpy((0.0, 0.0, 0.0), (0.0, 0.0, p.shake_angle * s))  # about the approach axis
            return bob * centre * turn

        self._hold_for(p.shake_duration, target)

    def _hold_for(self, duration: float, target_at: Callable[[float], Pose] | None = None,
                  quiescent: bool = False) -> None:
        """Step for `duration`, moving the hand along `target_at(t)` if given; checked every interval. With
        `quiescent`, a check that finds the object at rest in the hand for the last `quiescent_window` ends it
        early: every check until then is the full hold's own, so only a later drop would be labelled otherwise."""
        p = self.protocol
        steps = max(1, round(duration / self.dt))
        window = max(1, round(p.quiescent_window / self.dt))
        rest = _Rest(p.quiescent_speed * p.quiescent_window, p.quiescent_angular_speed * p.quiescent_window)
        for step in range(1, steps + 1):
            if target_at is not None:
                self.carrier.set_target(target_at(step * self.dt))
            self.world.step()
            if quiescent:
                rest.update(self._object_in_hand())
            if step % self.check_every == 0 or step == steps:
                self._check_stable()
                if not self.holding():
                    raise _Ended(GraspOutcome.DROPPED)
                if rest.steps >= window:
                    return

    def _object_in_hand(self) -> Pose:
        """The object's centre of mass frame in the hand's base frame."""
        c = self.client
        return Pose(*c.getBasePositionAndOrientation(self.gripper.body)).inverse() * \
            Pose(*c.getBasePositionAndOrientation(self.world.object.body))

    def judge_contacts(self) -> None:
        if self.finger_contacts() < self.protocol.min_contacts:
            raise _Ended(GraspOutcome.FEW_CONTACTS)

    def holding(self) -> bool:
        """The report's rule (TCP-object distance under the bound), made strict: the object touches the
        hand and not the ground. Without the contact test an object caught mid-fall between two checks
        would count as held."""
        return self.in_hand() and not self.client.getContactPoints(self.world.object.body, self.world.plane)

    def in_hand(self) -> bool:
        """The object is near the TCP and touches the hand."""
        position = self.client.getBasePositionAndOrientation(self.world.object.body)[0]
        near = math.dist(position, self.gripper.tcp_pose().position) < self.protocol.max_distance
        return near and self.finger_contacts() > 0

    def finger_contacts(self) -> int:
        """Number of gripper links touching the object."""
        return len(self._touching())

    def _touching(self) -> set[int]:
        """The gripper's links that touch the object."""
        return {point[3] for point in self.client.getContactPoints(self.gripper.body, self.world.object.body)}

    def result(self, outcome: GraspOutcome) -> TrialResult:
        frame = self.world.object.frame()
        if self.held_at is not None:
            self.hold_displacement = math.dist(self._object_in_tcp().position, self.held_at.position)
        lift = frame.position[2] - self.world.rest_pose.position[2]
        touching = self._touching()
        return TrialResult(self.grasp_in_object, outcome, len(touching), len(touching & self.gripper.finger_links), lift,
                           self.hold_displacement, frame)

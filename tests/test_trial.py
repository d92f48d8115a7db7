"""A grasp trial on real PyBullet: outcomes, and independence from the trials before it."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pybullet as pb
import pytest

from conftest import compose_config, spec_of
from graspexp.core.geometry import angle_between, quaternion_facing
from graspexp.dataset import GraspOutcome
from graspexp.sim.motion import trapezoid
from graspexp.sim.pose import Pose
from graspexp.sim.samplers import GraspCandidate
from graspexp.sim.simulator import Simulator
from graspexp.sim.trial import GraspProtocol, TrialResult, run_trial


def top_down(roll: float = 0.0) -> GraspCandidate:
    down = np.array([0.0, 0.0, -1.0])
    return GraspCandidate(tuple(down), quaternion_facing(down, roll), 0.15)


@pytest.fixture(scope="module")
def two_cube() -> Simulator:
    with Simulator(spec_of(compose_config(["gripper=two", "object=cube", "protocol.hold_duration=1.0"]))) as sim:
        yield sim


def test_top_down_grasp_lifts_and_holds_the_cube(two_cube: Simulator) -> None:
    result = run_trial(two_cube.world, top_down(), two_cube.spec.protocol)
    assert result.outcome is GraspOutcome.SUCCESS
    assert result.finger_contacts >= 2
    assert result.object_lift > 0.25  # lifted towards 0.35 m with the TCP
    # Features are the TCP at the grasp, in the object frame: just above the centre, pointing down.
    assert result.grasp_in_object.position[2] == pytest.approx(0.01, abs=0.006)
    assert abs(result.grasp_in_object.position[0]) < 0.005


def test_the_fingers_count_is_of_the_links_the_finger_joints_move(two_cube: Simulator) -> None:
    # The PR2's finger joints move its two fingers and their tips (four links); its palm is none of them. A top-down
    # grasp holds the cube by its fingertip pads: both counts see them, and only finger links touch it.
    hand = two_cube.gripper
    parents = {hand.client.getJointInfo(hand.body, link)[16] for link in hand.finger_links}
    assert len(hand.finger_links) == 4 and parents <= hand.finger_links | {-1}  # fingers and tips, on the palm
    assert -1 not in hand.finger_links  # the base link, the palm, is not a finger
    result = run_trial(two_cube.world, top_down(), two_cube.spec.protocol)
    assert result.finger_link_contacts == result.finger_contacts >= 2


def test_closing_short_of_the_object_is_no_contact(two_cube: Simulator) -> None:
    # Stop the TCP 10 cm above the cube's centre: the fingers close on air and the cube stays put.
    protocol = replace(two_cube.spec.protocol, approach_depth=-0.10)
    result = run_trial(two_cube.world, top_down(), protocol)
    assert result.outcome is GraspOutcome.NO_CONTACT
    assert not result.success and result.finger_contacts == 0
    assert result.object_lift == pytest.approx(0.0, abs=1e-3)


def test_friction_anchors_stop_a_held_cube_creeping_out_of_the_pads(two_cube: Simulator) -> None:
    # Pads across the cube at an angle: without anchors Bullet's friction drifts and the cube creeps out
    # of the pads and falls within a one-second hold; anchored (the default), it stays where they took it.
    across = top_down(roll=0.52)
    anchored = run_trial(two_cube.world, across, two_cube.spec.protocol)
    loose_spec = replace(two_cube.spec, physics=replace(two_cube.spec.physics, friction_anchors=False))
    with Simulator(loose_spec) as loose:
        creeping = run_trial(loose.world, across, loose_spec.protocol)
    assert anchored.success and anchored.hold_displacement < 0.002
    assert creeping.outcome is GraspOutcome.DROPPED


def test_trial_outcome_and_final_pose_do_not_depend_on_history(two_cube: Simulator) -> None:
    # Trials share one world, restored between them; each must end bit for bit as it does as the first
    # trial of a new world, whichever trials ran before it and in whichever order.
    candidates = [two_cube.candidate(0, grasp_id) for grasp_id in range(8)]
    protocol = two_cube.spec.protocol
    in_order = [run_trial(two_cube.world, c, protocol) for c in candidates]
    reversed_order = [run_trial(two_cube.world, c, protocol) for c in reversed(candidates)][::-1]
    for candidate, a, b in zip(candidates, in_order, reversed_order):
        with Simulator(two_cube.spec) as fresh:
            first = run_trial(fresh.world, candidate, protocol)
        assert a.outcome == b.outcome == first.outcome
        assert a.object_pose == b.object_pose == first.object_pose  # bit for bit, not approximately
        assert a.grasp_in_object == b.grasp_in_object == first.grasp_in_object
    outcomes = {r.outcome for r in in_order}  # successes and failures, so a leak between trials would show
    assert GraspOutcome.SUCCESS in outcomes and len(outcomes) > 1



def test_a_grasp_that_loses_the_object_while_lifting_stops_lifting(two_cube: Simulator) -> None:
    # Checked every 0.1 s during the lift, an object out of the hand ends the trial there, not at the top.
    protocol = two_cube.spec.protocol
    heights = {}
    for grasp_id in range(8):
        result = run_trial(two_cube.world, two_cube.candidate(0, grasp_id), protocol)
        heights.setdefault(result.outcome, []).append(two_cube.world.gripper.tcp_pose().position[2])
    assert min(heights[GraspOutcome.SLIPPED]) < protocol.lift_height - 0.1  # stopped on the way up
    assert min(heights[GraspOutcome.SUCCESS]) == pytest.approx(protocol.lift_height, abs=0.01)


@pytest.mark.parametrize("cruise, ramp", [(1.0, 0.0), (1.0, 0.25), (0.1, 0.25), (0.004, 0.25)])
def test_motion_profiles_end_at_the_goal_without_exceeding_the_top_speed(cruise: float, ramp: float) -> None:
    dt = 1.0 / 240.0
    fractions = trapezoid(cruise, ramp, dt)
    steps = np.diff(np.concatenate([[0.0], fractions]))
    assert fractions[-1] == 1.0 and (steps > 0).all()  # forward every step, exactly to the goal
    assert steps.max() <= dt / cruise * (1 + 1e-9)  # never faster than full speed (1 / cruise per second)
    if ramp == 0.0:
        np.testing.assert_array_equal(fractions, np.arange(1, len(fractions) + 1) / len(fractions))
    else:  # from rest and to rest, never accelerating harder than full speed reached over `ramp`
        assert steps[0] < steps.max() and steps[-1] < steps.max()
        accelerations = np.diff(np.concatenate([[0.0], steps, [0.0]])) / dt**2  # fraction per s^2
        assert np.abs(accelerations).max() <= 1.0 / (cruise * ramp) * (1 + 1e-6)


def same_rotation(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Equal quaternions up to sign, to 1e-6 per component."""
    return min(np.abs(np.subtract(a, b)).max(), np.abs(np.add(a, b)).max()) < 1e-6


def test_a_planned_motion_carries_the_tcp_along_a_line_turning_the_short_way(two_cube: Simulator) -> None:
    # The constraint targets are the hand's base frame, planned in numpy for every step at once; the TCP
    # they imply must follow the straight line and PyBullet's own slerp to the goal (to the precision,
    # about 1e-7, at which PyBullet reports the hand's base, from which the TCP offset is read here).
    gripper, carrier = two_cube.gripper, two_cube.world.carrier
    start = Pose.from_xyz_rpy((0.0, 0.0, 0.3), (3.0, 0.2, -0.5))
    two_cube.world.reset(start)
    base = Pose(*two_cube.world.client.getBasePositionAndOrientation(gripper.body))
    tcp_in_base = base.inverse() * gripper.tcp_pose()
    goal = Pose.from_xyz_rpy((0.05, -0.02, 0.1), (-3.0, 0.0, 0.5))  # rolls past pi: the short way is back
    motion = carrier.plan_motion(goal, 0.15, 1.0, 1.0 / 240.0, 0.25)
    fractions = trapezoid(max(math.dist(start.position, goal.position) / 0.15,
                               angle_between(start.orientation, goal.orientation) / 1.0), 0.25, 1.0 / 240.0)
    assert len(motion.com_positions) == len(fractions)
    for position, orientation, s in zip(motion.com_positions, motion.com_orientations, fractions):
        tcp = Pose(tuple(position), tuple(orientation)) * tcp_in_base
        line = np.asarray(start.position) + s * (np.asarray(goal.position) - np.asarray(start.position))
        np.testing.assert_allclose(tcp.position, line, atol=1e-6)
        expected = pb.getQuaternionSlerp(start.orientation, goal.orientation, s)
        assert same_rotation(tcp.orientation, expected)
    assert same_rotation(tcp.orientation, goal.orientation)

    # The carrier's target follows the motion however it ends: cut short (a slip raises out of the loop),
    # or followed to the goal. The next motion starts from there.
    for step in carrier.follow(motion):
        if step == 10:
            break
    np.testing.assert_allclose(carrier.target.position, motion.tcp_positions[9], atol=0)
    assert 0.0 < math.dist(carrier.target.position, start.position) < math.dist(goal.position, start.position)
    assert list(carrier.follow(motion)) == list(range(1, len(fractions) + 1))
    assert carrier.target == goal


# -- the protocol's shortcuts ----------------------------------------------------------------------------------------
def counted(sim: Simulator, candidate: GraspCandidate, protocol: GraspProtocol) -> tuple[TrialResult, int]:
    """A trial's result and the simulation steps it took."""
    before = sim.world.steps
    result = run_trial(sim.world, candidate, protocol)
    return result, sim.world.steps - before


def test_a_quiescent_hold_ends_early_with_the_full_hold_s_label() -> None:
    # The three-finger hand's top-down grasp: the cube settles in the fingers soon after the lift (it chatters in
    # place by micrometres), and the hold stops there; the full hold's 3 s leave it where it was.
    spec = spec_of(compose_config(["gripper=three", "object=cube"]))
    with Simulator(spec) as three_cube:
        full, full_steps = counted(three_cube, top_down(), replace(spec.protocol, quiescent_hold=False))
        quick, quick_steps = counted(three_cube, top_down(), spec.protocol)  # the default: a quiescent hold
    assert full.outcome is quick.outcome is GraspOutcome.SUCCESS
    assert full_steps - quick_steps > 240  # at least 1 of the 3 s not simulated
    assert quick.hold_displacement == pytest.approx(full.hold_displacement, abs=1e-4)


def test_a_quiescent_hold_still_sees_a_creeping_object_fall() -> None:
    # Unanchored, a cube across the pads creeps out and falls within the hold (see the friction anchor test):
    # it never rests in the hand, so the quiescent hold runs until the fall and labels it as the full one.
    spec = spec_of(compose_config(["gripper=two", "object=cube", "protocol.hold_duration=1.0", "sim.friction_anchors=false",
                                   "protocol.quiescent_hold=true"]))
    with Simulator(spec) as loose:
        result = run_trial(loose.world, top_down(roll=0.52), spec.protocol)
    assert result.outcome is GraspOutcome.DROPPED


def test_a_free_space_approach_skips_the_free_steps_and_grasps_as_the_full_one(two_cube: Simulator) -> None:
    protocol = two_cube.spec.protocol
    shortcut = replace(protocol, free_space_approach=True)
    full, full_steps = counted(two_cube, top_down(), protocol)
    quick, quick_steps = counted(two_cube, top_down(), shortcut)
    assert full.outcome is quick.outcome is GraspOutcome.SUCCESS
    assert full_steps - quick_steps > 100  # of the approach's 285 steps
    # The grasp the fingers close on: the hand arrived where the simulated approach would have had it.
    np.testing.assert_allclose(quick.grasp_in_object.position, full.grasp_in_object.position, atol=1e-6)
    # Closing on air, 10 cm above the cube: the same failure.
    short = replace(shortcut, approach_depth=-0.10)
    assert run_trial(two_cube.world, top_down(), short).outcome is GraspOutcome.NO_CONTACT
    assert run_trial(two_cube.world, top_down(), replace(protocol, approach_depth=-0.10)).outcome \
        is GraspOutcome.NO_CONTACT


def test_an_approach_that_starts_near_the_object_is_simulated_whole(two_cube: Simulator) -> None:
    # Starting 4 cm above the cube's centre, the fingertips are within the margin from the first step: nothing is
    # skipped, and the search for free steps leaves nothing behind: the trial ends bit for bit as the full one.
    near = GraspCandidate(top_down().direction, top_down().orientation, 0.04)
    protocol = two_cube.spec.protocol
    full, full_steps = counted(two_cube, near, protocol)
    quick, quick_steps = counted(two_cube, near, replace(protocol, free_space_approach=True))
    assert quick_steps == full_steps
    assert quick.object_pose == full.object_pose and quick.grasp_in_object == full.grasp_in_object


def test_shortcut_trials_do_not_depend_on_history(two_cube: Simulator) -> None:
    protocol = replace(two_cube.spec.protocol, quiescent_hold=True, free_space_approach=True)
    candidates = [two_cube.candidate(0, grasp_id) for grasp_id in range(4)]
    in_order = [run_trial(two_cube.world, c, protocol) for c in candidates]
    reversed_order = [run_trial(two_cube.world, c, protocol) for c in reversed(candidates)][::-1]
    with Simulator(two_cube.spec) as fresh:
        first = [run_trial(fresh.world, candidates[-1], protocol)]
    assert [r.object_pose for r in in_order] == [r.object_pose for r in reversed_order]
    assert in_order[-1].object_pose == first[0].object_pose

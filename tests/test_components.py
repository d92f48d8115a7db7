"""The component library on real PyBullet: every gripper holds a cube, the hand geometry the YAMLs state is the
hand's, meshes import with their own inertia and a cached decomposition, rests are found, surfaces are real."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pybullet as pb
import pytest
import trimesh
from pybullet_utils.bullet_client import BulletClient

from conftest import compose_config, options, spec_of
from graspexp import scene
from graspexp.core.geometry import quaternion_facing
from graspexp.core.settings import plain
from graspexp.dataset import GraspOutcome
from graspexp.sim.assets import DATA_DIR, materialize, resolve_asset
from graspexp.sim.grippers.parallel_jaw import MIN_FINGER_MASS
from graspexp.sim.meshes import count_parts
from graspexp.sim.objects.object_type import ObjectInstance, rest_orientation
from graspexp.sim.physics import PhysicsSettings
from graspexp.sim.pose import Pose
from graspexp.sim.registries import GRIPPERS, OBJECTS
from graspexp.sim.samplers import GraspCandidate
from graspexp.sim.simulator import Simulator
from graspexp.sim.trial import run_trial
from graspexp.sim.world import World
from graspexp.stages import run

SHORT = ["protocol.hold_duration=0.5"]


def top_down(roll: float = 0.0) -> GraspCandidate:
    down = np.array([0.0, 0.0, -1.0])
    return GraspCandidate(tuple(down), quaternion_facing(down, roll), 0.15)


@pytest.mark.parametrize("gripper", options("gripper"))
def test_every_gripper_closed_on_a_cube_holds_it(gripper: str) -> None:
    spec = spec_of(compose_config([f"gripper={gripper}", "object=cube", *SHORT]))
    with Simulator(spec) as sim:
        result = run_trial(sim.world, top_down(), spec.protocol)
    assert result.outcome is GraspOutcome.SUCCESS
    assert result.finger_contacts >= 2 and result.object_lift > 0.25
    assert result.hold_displacement < 0.005  # held still, not sliding out


@pytest.mark.parametrize("gripper", ["wsg50", "parallel_jaw"])
@pytest.mark.parametrize("coupled", [True, False])
def test_coupled_fingers_move_as_one(gripper: str, coupled: bool) -> None:
    # One finger's motor off, the other closing: coupled, the free finger is carried along; not, it stays open.
    spec = spec_of(compose_config([f"gripper={gripper}", "object=cube", f"gripper.couple_fingers={coupled}"]))
    hand = GRIPPERS.build(spec.gripper, physics=spec.physics, cache_dir=spec.assets)
    with World(spec.physics, OBJECTS.build(spec.object, cache_dir=spec.assets), hand) as world:
        hand = world.gripper  # the world's own, loaded
        world.reset(Pose((0.0, 0.0, 0.5)))
        hand.command_fingers(closed=True)
        free, driven = hand.joint_ids
        world.client.setJointMotorControl2(hand.body, free, pb.VELOCITY_CONTROL, force=0.0)
        for _ in range(60):
            world.step()
        (opened, closed), _ = hand.finger_joints.values()
        moved = [abs(world.client.getJointState(hand.body, joint)[0] - opened) for joint in (free, driven)]
    assert moved[1] > 0.2 * abs(closed - opened)  # the driven finger closed a good part of its way
    if coupled:
        assert moved[0] == pytest.approx(moved[1], rel=0.1)
    else:
        assert moved[0] < 0.1 * moved[1]


def test_soft_pads_give_under_the_grip() -> None:
    # The same top-down grasp of the cube with rigid pads and with soft ones: soft ones sink in further and still hold.
    depths = []
    for pads in ([], ["gripper.contact_stiffness=2500", "gripper.contact_damping=30"]):
        spec = spec_of(compose_config(["gripper=parallel_jaw", "object=cube", *SHORT, *pads]))
        with Simulator(spec) as sim:
            hand, world = sim.world.gripper, sim.world
            deepest: dict[str, float] = {}

            def after(phase: str) -> None:
                points = world.client.getContactPoints(hand.body, world.object.body)
                deepest[phase] = min((point[8] for point in points), default=0.0)

            assert run_trial(world, top_down(), spec.protocol, after).outcome is GraspOutcome.SUCCESS
            stiffness = [world.client.getDynamicsInfo(hand.body, link)[9] for link in (-1, *hand.joint_ids)]
        depths.append(-deepest["hold"])
    assert stiffness == [-1.0, 2500.0, 2500.0]  # the palm stays rigid, only the fingers give
    rigid, soft = depths
    assert 0.0 < rigid < 0.0005 and soft > 3.0 * rigid


def reach(world: World, direction: tuple[float, float, float]) -> float:
    """Distance from the TCP, along `direction` in the TCP frame, to the first hand surface a ray meets (m)."""
    tcp = world.gripper.tcp_pose()
    body, _, fraction, *_ = world.client.rayTest(tcp.position, (tcp * Pose(tuple(0.3 * np.asarray(direction)))).position)[0]
    assert body == world.gripper.body
    return fraction * 0.3


@pytest.mark.parametrize("gripper", options("gripper"))
def test_the_stated_hand_geometry_is_the_hand_s(gripper: str) -> None:
    # Rays from the open hand's TCP along its closing axis meet the pads max_opening apart (the PR2's fingertips
    # are not centred on its TCP; the three-finger hand has no closing axis: its fingers sit max_opening / 2 out).
    cfg = compose_config([f"gripper={gripper}", "object=cube"])
    spec = spec_of(cfg)
    hand = GRIPPERS.build(spec.gripper, physics=spec.physics, cache_dir=spec.assets)
    stated = plain(cfg.gripper)
    assert hand.geometry.max_opening == stated["max_opening"]
    with World(spec.physics, OBJECTS.build(spec.object, cache_dir=spec.assets), hand) as world:
        world.reset(Pose((0.0, 0.0, 0.5)))
        if hand.geometry.closing_axis is None:
            assert 2 * reach(world, (1.0, 0.0, 0.0)) == pytest.approx(hand.geometry.max_opening, abs=0.002)  # finger 0
        else:
            axis = np.asarray(hand.geometry.closing_axis)
            opening = reach(world, tuple(axis)) + reach(world, tuple(-axis))
            assert opening == pytest.approx(hand.geometry.max_opening, abs=0.002)
    assert hand.geometry.finger_depth > 0


def test_the_parallel_jaw_is_made_from_its_dimensions_and_kept_with_the_run(small_cfg, tmp_path: Path) -> None:
    cfg = small_cfg("gripper=parallel_jaw", "gripper.max_opening=0.07", "gripper.finger_length=0.04",
                    f"paths.outputs={tmp_path}", "stage=collect", "collect.num_grasps=2", "tracking.enabled=false",
                    *SHORT)
    hand = GRIPPERS.build(plain(cfg.gripper), cache_dir=cfg.paths.assets)
    assert hand.geometry.max_opening == 0.07 and hand.geometry.finger_depth == 0.04
    assert hand.geometry.closing_axis == (0.0, 1.0, 0.0)
    assert hand.finger_joints == {"left_finger_joint": (0.035, 0.0), "right_finger_joint": (0.035, 0.0)}
    assert hand.generated.parent == tmp_path / "assets" and GRIPPERS.build(plain(cfg.gripper), cache_dir=cfg.paths.assets).generated == \
        hand.generated  # content-addressed: the same dimensions, the same file
    run(cfg, tmp_path / "run")
    assert (tmp_path / "run" / "gripper.urdf").read_text() == hand.generated.read_text()


def test_the_parallel_jaw_s_default_finger_mass_is_sized_for_the_run_s_solver(tmp_path: Path) -> None:
    # A position motor's force ceiling grows with the solver iterations: three times as many need a third of the
    # mass to press with the same force (a force high enough that the mass stays above its minimum).
    cfg = {"type": "parallel_jaw", "finger_force": 60.0}
    shipped = GRIPPERS.build(cfg, physics=PhysicsSettings(), cache_dir=str(tmp_path)).finger_mass
    assert shipped == GRIPPERS.build(cfg, cache_dir=str(tmp_path)).finger_mass  # the shipped physics by default
    thrice = GRIPPERS.build(cfg, physics=PhysicsSettings(solver_iterations=150), cache_dir=str(tmp_path)).finger_mass
    assert thrice == pytest.approx(shipped / 3.0, rel=1e-12) and thrice > MIN_FINGER_MASS


def test_a_urdf_naming_pybullet_data_meshes_loads_through_an_absolute_copy(tmp_path: Path) -> None:
    panda = resolve_asset("grippers/panda_hand.urdf", "gripper.urdf")
    copy = materialize(panda, tmp_path)
    assert copy.parent == tmp_path and materialize(panda, tmp_path) == copy
    assert 'filename="package://' not in copy.read_text() and str(DATA_DIR / "franka_panda/meshes") in copy.read_text()
    client = BulletClient(connection_mode=pb.DIRECT)
    try:
        with pytest.raises(pb.error):
            client.loadURDF(str(panda))  # as written, PyBullet cannot find its meshes
        assert client.getNumJoints(client.loadURDF(str(copy))) == 2
    finally:
        client.disconnect()
    duck = resolve_asset("duck_vhacd.urdf", "object.urdf")
    assert materialize(duck, tmp_path) == duck  # nothing to rewrite: loaded as it is


def write_box(path: Path, extents: tuple[float, float, float] = (0.04, 0.05, 0.06)) -> Path:
    trimesh.creation.box(extents=extents).export(path)
    return path


def test_a_mesh_file_collects_and_decomposes_once(small_cfg, tmp_path: Path) -> None:
    mesh = write_box(tmp_path / "block.obj")
    cfg = small_cfg("object=mesh", f"object.mesh={mesh}", "object.name=block", f"paths.outputs={tmp_path}",
                    "stage=collect", "collect.num_grasps=4", "tracking.enabled=false", *SHORT)
    first = OBJECTS.build(plain(cfg.object), cache_dir=cfg.paths.assets)
    assert first.decomposed and first.collision.parent == tmp_path / "assets"
    run(cfg, tmp_path / "run")  # validation and the worker build it again: from the cache
    again = OBJECTS.build(plain(cfg.object), cache_dir=cfg.paths.assets)
    assert not again.decomposed and again.collision == first.collision
    dataset = pd.read_parquet(tmp_path / "run" / "dataset.parquet")
    assert len(dataset) == 4 and set(dataset["object"]) == {"block"}
    assert dataset["success"].any()  # a 4 cm block in the PR2's hand: some grasps hold


@pytest.mark.parametrize("method, options", [("coacd", {"threshold": 0.3}), ("vhacd", {"resolution": 10000}),
                                             ("hull", {})])
def test_every_decomposition_loads_as_one_hull_per_part(method: str, options: dict, tmp_path: Path) -> None:
    mesh = write_box(tmp_path / "block.ply")  # PLY: its visual is converted to OBJ, which PyBullet reads
    obj = OBJECTS.build({"type": "mesh_object", "mesh": str(mesh), "decomposition": method,
                         "decomposition_options": options}, cache_dir=str(tmp_path / "cache"))
    assert obj.decomposed and count_parts(obj.collision) >= 1
    client = BulletClient(connection_mode=pb.DIRECT)
    try:
        low, high = client.getAABB(obj.create_body(client, Pose((0.0, 0.0, 0.0))))
    finally:
        client.disconnect()
    assert np.subtract(high, low) == pytest.approx([0.04, 0.05, 0.06], abs=0.01)  # a compound's box has margins


def test_a_mesh_object_has_its_own_inertia_not_a_box_s(tmp_path: Path) -> None:
    # An L of two bars 1 mm apart: its centre of mass is off its bounding box's centre, its principal axes turned.
    solid = trimesh.util.concatenate([trimesh.creation.box((0.06, 0.02, 0.02)),
                                      trimesh.creation.box((0.02, 0.04, 0.02),
                                                           trimesh.transformations.translation_matrix((0.02, 0.031, 0)))])
    path = tmp_path / "ell.stl"
    solid.export(path)
    obj = OBJECTS.build({"type": "mesh_object", "mesh": str(path), "scale": 2.0, "mass": 0.3,
                         "decomposition": "hull"}, cache_dir=str(tmp_path))
    scaled = trimesh.load(path, force="mesh")
    scaled.apply_scale(2.0)
    scaled.density = 0.3 / scaled.volume
    client = BulletClient(connection_mode=pb.DIRECT)
    try:
        body = obj.create_body(client, Pose((0.0, 0.0, 1.0)))
        mass, _, diagonal, centre, axes = client.getDynamicsInfo(body, -1)[:5]
    finally:
        client.disconnect()
    assert mass == pytest.approx(0.3)
    assert centre == pytest.approx(tuple(scaled.center_mass), abs=1e-6)
    assert sorted(diagonal) == pytest.approx(sorted(scaled.principal_inertia_components), rel=1e-6)
    rotation = np.asarray(pb.getMatrixFromQuaternion(axes)).reshape(3, 3)
    inertia = rotation @ np.diag(diagonal) @ rotation.T  # the tensor PyBullet uses, in the object frame
    assert inertia == pytest.approx(scaled.moment_inertia, abs=1e-9)


def test_a_found_rest_is_at_rest_and_the_same_for_every_run_seed() -> None:
    spec = spec_of(compose_config(["object=mug"]))
    other_seed = spec_of(compose_config(["object=mug", "seed=7"]))
    with World(spec.physics, OBJECTS.build(spec.object, cache_dir=spec.assets), GRIPPERS.build(spec.gripper, physics=spec.physics, cache_dir=spec.assets)) as world:
        world.reset(Pose((0.0, 0.0, 0.5)))
        for _ in range(240):
            world.step()
        still = world.object.frame()
        height = -5.0 * world.rest.approach_depth  # null depth: a fifth of the height at rest
        low, high = world.client.getAABB(world.object.body)
    assert math.dist(still.position, world.rest_pose.position) < 1e-4  # it stays where it was found
    assert height == pytest.approx(high[2] - low[2], abs=1e-4)  # it settles on by micrometres
    found = rest_orientation(other_seed.physics, OBJECTS.build(other_seed.object, cache_dir=other_seed.assets))
    assert found == pytest.approx(world.rest_pose.rpy, abs=1e-9)
    upright = np.asarray(pb.getMatrixFromQuaternion(world.rest_pose.orientation)).reshape(3, 3)[:, 2]
    assert upright[2] > 0.99  # the mug rights itself: it stands on its bottom


def test_a_given_rest_is_kept() -> None:
    spec = spec_of(compose_config(["object=duck"]))
    assert rest_orientation(spec.physics, OBJECTS.build(spec.object, cache_dir=spec.assets)) == pytest.approx((1.5707963, 0.0, 0.0))


@pytest.mark.parametrize("name, watertight, close", [("cube", True, True), ("duck", True, True), ("bunny", True, False),
                                                      ("random", True, False), ("mug", False, False)])
def test_the_surface_mesh_is_the_object_s_surface(name: str, watertight: bool, close: bool) -> None:
    obj = scene([f"object={name}"]).object
    surface = obj.surface_mesh()
    assert surface.is_watertight is watertight  # the mug's visual mesh is open at its rim; the others are closed
    if name == "cube":
        assert surface.volume == pytest.approx(0.05**3) and surface.extents == pytest.approx([0.05] * 3)
    # Vertical rays through the object in its own frame meet the surface inside PyBullet's collision shapes, which
    # enclose it: convex hulls carry a ~1 mm margin and fill concavities (the bunny's 17 hulls fill its dents by
    # 4 mm at the median, the random objects' hulls their blobs', the mug's its inside); where they fit, at its height.
    low, high = surface.bounds
    xs, ys = np.meshgrid(np.linspace(low[0], high[0], 15), np.linspace(low[1], high[1], 15))
    starts = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, high[2] + 0.05)])
    ends = starts - [0.0, 0.0, high[2] - low[2] + 0.1]
    client = BulletClient(connection_mode=pb.DIRECT)
    try:
        instance = ObjectInstance.load(obj, client, Pose((0.0, 0.0, 0.0)))
        instance.place(Pose((0.0, 0.0, 0.0)))
        pybullet_hits = client.rayTestBatch(starts.tolist(), ends.tolist())
    finally:
        client.disconnect()
    found = np.array([hit[0] == instance.body for hit in pybullet_hits])
    found_z = np.array([hit[3][2] for hit in pybullet_hits])
    points, rays, _ = surface.ray.intersects_location(starts, np.tile([0.0, 0.0, -1.0], (len(starts), 1)),
                                                      multiple_hits=False)
    hit = np.zeros(len(starts), bool)
    hit[rays] = True
    top = np.full(len(starts), np.nan)
    top[rays] = points[:, 2]
    both = hit & found
    assert (hit == found).mean() > 0.8 and both.sum() > 20
    assert (found_z[both] > top[both] - 0.002).mean() > 0.95
    if close:
        assert np.median(np.abs(found_z[both] - top[both])) < 0.003

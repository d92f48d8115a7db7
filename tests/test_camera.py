"""The depth camera: its clouds lie on what it looks at, its noise comes from the seed, a planner reads its views
(features.source=view, the view samplers), and it changes what the planner knows, never the physics."""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd
import pytest
import trimesh

from conftest import SMALL, compose_config
from graspexp.core.errors import ConfigError
from graspexp.learn.geometry import Surface
from graspexp.sim.camera import DepthCamera, observe_alone, view_rng
from graspexp.sim.samplers import NoCandidate
from graspexp.stages import run
from graspexp.stages.scene import Scene
from graspexp.stages.settings import Settings

SMALL_VIEW = {"width": 160, "height": 120, "fx": 540 / 4, "fy": 540 / 4}  # VGN's camera at a quarter of its pixels


def scene_of(*overrides: str) -> Scene:
    return Scene(Settings.from_config(compose_config(list(overrides))))


def world_mesh(scene: Scene) -> trimesh.Trimesh:
    """The object's visual surface where it rests in the world: what the camera renders."""
    mesh = scene.object.surface_mesh()
    transform = np.eye(4)
    transform[:3, :3] = trimesh.transformations.quaternion_matrix(
        np.roll(scene.rest.pose.orientation, 1))[:3, :3]
    transform[:3, 3] = scene.rest.pose.position
    mesh.apply_transform(transform)
    return mesh


@pytest.mark.parametrize("polar, count", [(60.0, 1), (0.0, 1), (30.0, 6)])
def test_a_clean_view_lies_on_the_surface_it_sees_and_its_normals_face_the_camera(polar: float, count: int) -> None:
    scene = scene_of("object=duck")
    camera = DepthCamera(polar_deg=polar, count=count, voxel_size=0.0, **SMALL_VIEW)
    seen = observe_alone(camera, scene.object, scene.rest, view_rng(0, "duck"))
    assert len(seen.points) > 100
    _, distance, _ = trimesh.proximity.closest_point(world_mesh(scene), seen.points)
    assert distance.max() < 1e-5  # each pixel back-projected where the renderer sampled it
    towards = [min(seen.eyes, key=lambda eye: np.linalg.norm(eye - point)) - point for point in seen.points]
    assert (np.einsum("ij,ij->i", seen.normals, np.asarray(towards)) > 0).mean() > 0.97
    if polar == 0.0:  # straight down: only the top of the duck, nothing below its middle seen from below
        assert seen.points[:, 2].min() > 0.003


def test_the_ground_left_out_of_a_view_of_one_object_changes_none_of_its_pixels() -> None:
    import pybullet_data

    from graspexp.sim.engine import connect
    from graspexp.sim.objects.object_type import ObjectInstance
    from graspexp.sim.physics import build_ground

    scene = scene_of("object=mug")
    camera = DepthCamera(noise="dex", **SMALL_VIEW)
    client = connect()
    client.setAdditionalSearchPath(pybullet_data.getDataPath())
    build_ground(client, scene.settings.sim)
    body = ObjectInstance.load(scene.object, client, scene.rest.pose).body
    grounded = camera.observe(client, scene.rest.centre, [body], view_rng(0, "mug"))
    client.disconnect()
    alone = observe_alone(camera, scene.object, scene.rest, view_rng(0, "mug"))
    np.testing.assert_array_equal(grounded.depth, alone.depth)
    np.testing.assert_array_equal(grounded.points, alone.points)


def test_the_noise_comes_from_the_seed_and_the_object_and_dex_moves_the_cloud_until_the_table_calibrates_it() -> None:
    scene = scene_of("object=duck")
    clean = DepthCamera(**SMALL_VIEW)
    noisy = DepthCamera(noise="dex", field_probability=0.0, calibrate=False, **SMALL_VIEW)
    see = lambda camera, seed: observe_alone(camera, scene.object, scene.rest,  # noqa: E731
                                             view_rng(seed, "duck"))
    first, again, other = see(noisy, 0), see(noisy, 0), see(noisy, 1)
    np.testing.assert_array_equal(first.points, again.points)
    assert not np.array_equal(first.points, other.points)
    np.testing.assert_array_equal(see(clean, 0).points, see(clean, 1).points)  # no noise: nothing drawn
    truth = see(DepthCamera(voxel_size=0.0, **SMALL_VIEW), 0)
    scaled = see(DepthCamera(noise="dex", field_probability=0.0, voxel_size=0.0, calibrate=False, **SMALL_VIEW), 0)
    ratio = scaled.depth[0][truth.mask[0]] / truth.depth[0][truth.mask[0]]
    assert np.ptp(ratio) < 1e-2 and abs(ratio.mean() - 1.0) < 0.15  # one Gamma factor for the whole image
    calibrated = see(DepthCamera(noise="dex", field_probability=0.0, voxel_size=0.0, **SMALL_VIEW), 0)
    np.testing.assert_allclose(calibrated.points, truth.points, atol=1e-9)  # the table gives the factor back
    gaussian = see(DepthCamera(noise="gaussian", noise_std=0.002, voxel_size=0.0, calibrate=False, **SMALL_VIEW), 0)
    spread = (gaussian.depth[0] - truth.depth[0])[truth.mask[0]]
    assert 0.0015 < spread.std() < 0.0025


def test_a_camera_changes_what_the_planner_knows_never_the_labels(tmp_path, caplog) -> None:
    rows = {}
    for camera, resume in (("none", "false"), ("side", str(tmp_path / "none"))):  # the camera's run resumes the other
        with caplog.at_level(logging.INFO, logger="graspexp"):
            run(compose_config([*SMALL, "tracking.enabled=false", "stage=collect", "collect.num_grasps=6",
                                f"camera={camera}", f"collect.resume={resume}"]), tmp_path / camera)
        rows[camera] = pd.read_parquet(tmp_path / camera / "dataset.parquet")
    assert "resume: 1 finished collect chunks" in caplog.text  # no trial ran again: they are the same trials
    pd.testing.assert_frame_equal(rows["none"], rows["side"])
    assert not (tmp_path / "none" / "views").exists()
    view = Surface.load(tmp_path / "side" / "views" / "cube.npz")
    whole = Surface.load(tmp_path / "side" / "surfaces" / "cube.npz")
    gap = np.linalg.norm(view.points[:, None] - whole.points[None], axis=2).min(axis=1)
    assert np.percentile(gap, 95) < 4e-3  # the view, in the object's frame, on its surface
    np.testing.assert_allclose(view.up, whole.up, atol=1e-3)  # the view: as it settled; the surface: its rest_rpy
    with np.load(tmp_path / "side" / "views" / "cube.npz") as saved:
        assert saved["depth"].shape == (1, 480, 640)
    # Where it was seen from, in the object's frame: 0.6 m from the cube's middle, 60 degrees off the vertical.
    (eye,) = view.viewpoints - whole.points.mean(axis=0)
    assert np.linalg.norm(eye) == pytest.approx(0.6, abs=0.01) and eye @ view.up == pytest.approx(0.3, abs=0.01)
    # Its views travel with its dataset: training on them needs no camera of its own, but a dataset without them does.
    from graspexp.stages.surfaces import check_source

    planner = scene_of("features=geometry", "features.source=view")
    check_source(planner, planner.features, "features.source", folder=tmp_path / "side")
    with pytest.raises(ConfigError, match="features.source='view'.*camera=none sees nothing"):
        check_source(planner, planner.features, "features.source", folder=tmp_path / "none")


def test_view_samplers_draw_only_on_what_the_camera_saw() -> None:
    for sampler in ("view_antipodal", "view_normal"):
        scene = scene_of("gripper=panda", "object=duck", "camera=top", f"sampler={sampler}")
        seen = scene.observation("test")
        for k in range(5):
            candidate = scene.sampler.sample(np.random.default_rng([3, k]))
            aim = np.asarray(seen.target) + np.asarray(candidate.offset)
            if sampler == "view_normal":  # the aim point is a cloud point
                assert np.linalg.norm(seen.points - aim, axis=1).min() < 1e-9
            else:  # the middle of two cloud points: the top view sees no side, so the pair is on the top's rim
                assert aim[2] > 0.02
    with pytest.raises(ConfigError, match="camera='none' is not valid: expected a depth camera"):
        scene_of("gripper=panda", "object=duck", "sampler=view_normal").prepare()


def test_a_view_that_misses_the_object_gives_no_candidate_and_says_why() -> None:
    scene = scene_of("gripper=panda", "object=duck", "camera=side", "sampler=view_normal",
                     "camera.workspace=0.001")  # cropped to a millimetre: nothing of the duck is left
    with pytest.raises(NoCandidate, match="views that see the object.*widen camera.workspace"):
        scene.sampler.sample(np.random.default_rng(0))


def test_a_sensor_cloud_s_normals_face_the_sensor_given_its_position() -> None:
    scene = scene_of("object=cube")
    seen = observe_alone(DepthCamera(polar_deg=0.0, **SMALL_VIEW), scene.object, scene.rest,
                         view_rng(0, "cube"))
    surface = Surface.checked(seen.points, viewpoint=seen.eyes[0])  # as score_grasps(..., viewpoint=) takes it
    top = seen.points[:, 2] > seen.points[:, 2].max() - 1e-3
    assert top.mean() > 0.9 and (surface.normals[top] @ [0.0, 0.0, 1.0] > 0.99).all()


def test_a_study_from_views_is_tagged_and_headlined_as_one(tmp_path) -> None:
    """Planned from one view with its occlusion cues, end to end: views beside the dataset, the run's tags name the
    feature set with its cloud and cues and the camera, its Headline section shows top-1 against the random pick and
    the pose-only baseline."""
    import mlflow

    from conftest import tracking_overrides

    run(compose_config(["experiment=novel_objects", "hydra.mode=RUN", "debug=small", "gripper=panda", "camera=side",
                        "features.source=view", "features.occlusion=true", "sampler=view_normal", "object.limit=4",
                        "collect.num_grasps=10",
                        "evaluate.num_grasps=6", "evaluate.objects={split: test, limit: 2}", "evaluate.learning_curve=[]",
                        "train.outer_folds=2", "render.enabled=false", *tracking_overrides(tmp_path)]), tmp_path / "run")
    assert sorted(p.name for p in (tmp_path / "run" / "views").iterdir()) == \
        sorted(f"random_{i}.npz" for i in (1, 2, 3, 4, 0, 10))  # the four training objects and the two test ones
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    (found,) = mlflow.search_runs(search_all_experiments=True, output_format="list")
    assert found.data.tags["features"] == "geometry (view, occlusion)" and found.data.tags["camera"] == "side"
    metrics = found.data.metrics
    for name in ("eval/top_1_success", "eval/top_1_success_of_oracle", "eval/base_rate", "eval_baseline/top_1_success"):
        assert metrics[f"Headline/{name.replace('/', '_')}"] == metrics[name]


def test_one_side_view_of_a_flat_object_gives_pairs_only_where_its_extent_stands_for_the_unseen_side() -> None:
    flat = ["gripper=panda", "object=random", "object.index=20", "camera=side", "sampler=view_antipodal"]
    with pytest.raises(ConfigError, match="antipodal pair"):  # its sides are barely seen, its far side not at all
        scene_of(*flat, "sampler.far_side=seen").prepare()
    scene = scene_of(*flat)
    seen = scene.observation("test")
    candidate = scene.sampler.sample(np.random.default_rng(0))
    aim = np.asarray(seen.target) + np.asarray(candidate.offset)
    assert np.linalg.norm(seen.points - aim, axis=1).min() < 0.04  # between the fingers: what the camera saw

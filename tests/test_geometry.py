"""Scoring grasps from the object's geometry: features of the surface in the hand's frame, unchanged when the object
and the hand move together and changed with the object; a saved geometry model scores grasps on a point cloud it is
given with PyBullet unimportable; a novel-object run in one command, with its baseline and learning curve."""

from __future__ import annotations

import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import compose_config
from graspexp.core.errors import ConfigError
from graspexp.core.geometry import matrix_to_quaternion, quaternion_product, rotation_matrices
from graspexp.learn.features import TCP_COLUMNS
from graspexp.learn.geometry import Surface, SurfaceFeatures, score_grasps, surface_step, with_surface_columns
from graspexp.learn.models import load_model, save_model
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.sim.grippers.hand import HandGeometry
from graspexp.stages import run
from graspexp.stages.surfaces import described

HAND = HandGeometry(0.08, 0.04, (0.0, 1.0, 0.0))


def _box(size: tuple[float, float, float], count: int, seed: int) -> Surface:
    """Points uniform on the faces of a box centred on the origin (by area), with their outward normals."""
    rng = np.random.default_rng(seed)
    half = np.asarray(size) / 2.0
    areas = np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]])
    axis = rng.choice(3, size=count, p=areas / areas.sum())
    sign = rng.choice([-1.0, 1.0], size=count)
    points = rng.uniform(-half, half, size=(count, 3))
    points[np.arange(count), axis] = sign * half[axis]
    normals = np.zeros((count, 3))
    normals[np.arange(count), axis] = sign
    return Surface(points, normals, np.array([0.0, 0.0, 1.0]))


def _grasps(count: int, seed: int) -> np.ndarray:
    """Top-down-ish TCP poses (x, y, z, qx, qy, qz, qw) near the origin."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(count):
        tilt, yaw = rng.uniform(-0.4, 0.4), rng.uniform(-np.pi, np.pi)
        down = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])  # TCP z pointing down
        turn = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
        lean = np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
        rows.append([*rng.uniform(-0.02, 0.02, 2), rng.uniform(0.0, 0.03), *matrix_to_quaternion(turn @ lean @ down)])
    return np.array(rows)


def test_features_do_not_change_when_object_and_hand_move_together_and_change_with_the_object() -> None:
    step = SurfaceFeatures(HAND.max_opening, HAND.finger_depth, HAND.closing_axis)
    surface, grasps = _box((0.05, 0.03, 0.04), 2048, seed=1), _grasps(40, seed=2)
    features = step.describe(grasps, surface)
    assert features.shape == (40, len(step.names())) and np.isfinite(features).all()
    assert features[:, 2].max() > 0  # some grasps hold some of the box between the fingers
    rotation = rotation_matrices(np.array([[0.3, -0.5, 0.2, 0.787]]) / np.linalg.norm([0.3, -0.5, 0.2, 0.787]))[0]
    shift = np.array([0.4, -1.2, 0.7])
    moved = Surface(surface.points @ rotation.T + shift, surface.normals @ rotation.T, rotation @ surface.up)
    quaternion = matrix_to_quaternion(rotation)
    moved_grasps = np.column_stack([grasps[:, :3] @ rotation.T + shift,
                                    [quaternion_product(np.array(quaternion), q) for q in grasps[:, 3:]]])
    np.testing.assert_allclose(step.describe(moved_grasps, moved), features, atol=1e-9)
    wider = step.describe(grasps, _box((0.07, 0.03, 0.04), 2048, seed=1))
    assert not np.allclose(wider, features)
    width = step.names().index("surface_width")
    assert wider[:, width].max() > features[:, width].max()  # the wider box is wider between the fingers


def test_rows_are_described_on_their_own_objects_surface() -> None:
    step = SurfaceFeatures(HAND.max_opening, HAND.finger_depth, HAND.closing_axis, images=False)
    grasps = _grasps(6, seed=3)
    rows = pd.DataFrame(grasps, columns=TCP_COLUMNS).assign(object=["a", "b"] * 3)
    surfaces = {"a": _box((0.05, 0.03, 0.04), 1024, 4), "b": _box((0.02, 0.02, 0.02), 1024, 5)}
    described = with_surface_columns(rows, step, surfaces)
    assert list(described.columns[:8]) == [*TCP_COLUMNS, "object"] and len(step.names()) == 11
    np.testing.assert_array_equal(described[step.names()].to_numpy()[1::2], step.describe(grasps[1::2], surfaces["b"]))



def test_an_object_whose_view_saw_too_little_is_left_out_of_training_rows_and_refused_elsewhere(caplog) -> None:
    """A view that saw almost nothing of an object (GIGA's noise, uncalibrated, can move it below the crop)."""
    features = FEATURES.build({"type": "geometry", "resolution": 4, "source": "view"}, hand=HAND)
    rows = pd.DataFrame(_grasps(6, seed=3), columns=TCP_COLUMNS).assign(object=["a", "b"] * 3)
    empty = Surface(np.zeros((0, 3)), np.zeros((0, 3)), np.array([0.0, 0.0, 1.0]))
    clouds = {"view": {"a": _box((0.05, 0.03, 0.04), 1024, 4), "b": empty}}
    with caplog.at_level(logging.WARNING, logger="graspexp"):
        kept = described(rows, features, clouds, "train.dataset", leave_out_thin=True)
    assert kept["object"].tolist() == ["a"] * 3
    assert [r.getMessage() for r in caplog.records] == [
        "object b left out of the rows: its view cloud holds 0 points, fewer than the 12 a grasp is described on"]
    with pytest.raises(ConfigError, match=r"evaluate\.model=.*1 of 2 objects' hold fewer: b \(0\)"):
        described(rows, features, clouds, "evaluate.model")  # fresh grasps are scored all, or not at all
    with pytest.raises(ConfigError, match=r"train\.dataset=.*2 of 2 objects' hold fewer"):
        described(rows, features, {"view": {"a": empty, "b": empty}}, "train.dataset", leave_out_thin=True)

def _geometry_model(tmp_path: Path) -> Path:
    """A real geometry pipeline (feature set, forest) fitted on grasps of two boxes, labelled by whether the box
    fits between the fingers, and saved."""
    features = FEATURES.build({"type": "geometry", "resolution": 4}, hand=HAND)
    tunable = CLASSIFIERS.build({**dict(compose_config([]).classifier), "grid": [{}]}, features=features, seed=0)
    step = surface_step(features)
    rows = []
    for name, size in (("narrow", (0.05, 0.03, 0.04)), ("wide", (0.12, 0.09, 0.04))):
        grasps = pd.DataFrame(_grasps(60, seed=len(name)), columns=TCP_COLUMNS).assign(object=name)
        rows.append(with_surface_columns(grasps, step, {name: _box(size, 1024, 7)}))
    data = pd.concat(rows, ignore_index=True)
    label = data["object"] == "narrow"
    model = tunable.pipeline.fit(data, label)
    return save_model(model, tmp_path / "model.skops")


@pytest.mark.slow
def test_a_saved_geometry_model_scores_grasps_on_given_points_without_pybullet(tmp_path: Path) -> None:
    path = _geometry_model(tmp_path)
    surface = _box((0.05, 0.03, 0.04), 1024, 9)
    np.save(tmp_path / "points.npy", surface.points)
    np.save(tmp_path / "grasps.npy", _grasps(10, seed=4))
    script = f"""
import sys
class NoPybullet:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("pybullet", "pybullet_data", "pybullet_utils"):
            raise ImportError("pybullet is not importable here")
sys.meta_path.insert(0, NoPybullet())
import numpy as np
from graspexp.learn.models import load_model
from graspexp.learn.geometry import score_grasps
model = load_model({str(path)!r})
scores = score_grasps(model, np.load({str(tmp_path / 'grasps.npy')!r}), np.load({str(tmp_path / 'points.npy')!r}))
assert not any(name.startswith("pybullet") for name in sys.modules)
print(",".join(f"{{s:.6f}}" for s in scores))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    scores = np.array([float(s) for s in done.stdout.strip().split(",")])
    assert scores.shape == (10,) and ((scores >= 0) & (scores <= 1)).all()
    here = score_grasps(load_model(path), _grasps(10, seed=4), surface.points)  # normals estimated, as there
    np.testing.assert_allclose(here, scores, atol=1e-6)
    assert here.mean() > 0.5  # the narrow box's grasps were the successful ones


def test_bad_points_and_pose_models_are_one_line_errors(tmp_path: Path) -> None:
    model = load_model(_geometry_model(tmp_path))
    grasps = _grasps(3, seed=1)
    with pytest.raises(ConfigError, match=r"points.*\(n, 3\)") as caught:
        score_grasps(model, grasps, np.zeros((100, 2)))
    assert "\n" not in str(caught.value)
    with pytest.raises(ConfigError, match="points"):
        score_grasps(model, grasps, None)
    with pytest.raises(ConfigError, match="normals"):
        score_grasps(model, grasps, np.zeros((100, 3)), normals=np.zeros((5, 3)))
    with pytest.raises(ConfigError, match="grasps"):
        score_grasps(model, grasps[:, :5], _box((0.05, 0.03, 0.04), 100, 1).points)
    pose = CLASSIFIERS.build({**dict(compose_config([]).classifier), "grid": [{}]},
                             features=FEATURES.build({"type": "rotation"}), seed=0).pipeline
    pose.fit(pd.DataFrame(grasps, columns=TCP_COLUMNS), [True, False, True])
    with pytest.raises(ConfigError, match="features=geometry"):
        score_grasps(pose, grasps, _box((0.05, 0.03, 0.04), 100, 1).points)


def test_a_model_file_is_taken_as_it_is_and_millimetres_are_named(tmp_path: Path) -> None:
    path = _geometry_model(tmp_path)
    grasps, points = _grasps(5, seed=2), _box((0.05, 0.03, 0.04), 400, 1).points
    np.testing.assert_array_equal(score_grasps(path, grasps, points), score_grasps(load_model(path), grasps, points))
    with pytest.raises(ConfigError, match=r"points='a cloud 50 across' is not valid: expected points in metres.*"
                                          r"\n  hint: in millimetres\? divide them by 1000"):
        score_grasps(path, grasps * [1000, 1000, 1000, 1, 1, 1, 1], points * 1000)
    with pytest.raises(ConfigError, match=r"grasps='a TCP .* from the cloud'.*\n  hint: in millimetres"):
        score_grasps(path, grasps * [1000, 1000, 1000, 1, 1, 1, 1], points)


def test_grasps_without_a_pose_get_no_score_but_an_error_naming_them(tmp_path: Path) -> None:
    model = load_model(_geometry_model(tmp_path))
    grasps = _grasps(4, seed=1)
    grasps[2, 0] = np.nan
    with pytest.raises(ConfigError, match=r"grasps='rows 2 \(NaN or infinity\)'") as caught:
        score_grasps(model, grasps, _box((0.05, 0.03, 0.04), 100, 1).points)
    assert "\n" not in str(caught.value).split("\n  hint")[0]


SET_RUN = ["debug=small", "sampler=hemisphere_wide", "gripper=two", "tracking.enabled=false", "collect.num_grasps=12", "evaluate.num_grasps=6",
           "classifier.grid=[{n_estimators:[10]}]", "render.enabled=false", "features=geometry",
           "object=random_set", "object.split=train", "object.indices=[4,5,6]"]


@pytest.mark.slow
def test_one_command_trains_on_some_objects_and_evaluates_on_others_beside_a_pose_baseline(tmp_path: Path) -> None:
    metrics = run(compose_config([*SET_RUN, "evaluate.objects={split: test, indices: [40, 50]}",
                                  "evaluate.learning_curve=[1,3]"]), tmp_path / "run")
    folder = tmp_path / "run"
    assert sorted(p.name for p in (folder / "surfaces").iterdir()) == \
        ["random_4.npz", "random_40.npz", "random_5.npz", "random_50.npz", "random_6.npz"]
    assert pd.read_csv(folder / "objects.csv")["object"].tolist() == ["random_40", "random_50"]
    assert metrics["eval/objects"] == 2 and "eval_baseline/top_1_success" in metrics
    assert "train_baseline/roc_auc_mean" in metrics and (folder / "baseline.skops").is_file()
    curve = pd.read_csv(folder / "learning_curve.csv")
    assert set(curve["training_objects"]) <= {1, 3} and set(curve["model"]) == \
        {"features=geometry", "pose-only baseline (features=rotation)"}
    # At all the training objects the curve's model is the run's own: the same figures as the run's metrics.
    last = curve[curve["training_objects"] == 3].set_index("model")
    for model, prefix in (("features=geometry", "eval"), ("pose-only baseline (features=rotation)", "eval_baseline")):
        assert last.loc[model, "roc_auc"] == pytest.approx(metrics[f"{prefix}/roc_auc"], abs=1e-12)
        assert last.loc[model, "top_1_success"] == pytest.approx(metrics[f"{prefix}/top_1_success"], abs=1e-12)
    assert (folder / "learning_curve.png").is_file()
    with pytest.raises(ConfigError, match="random_5"):  # evaluation objects among the training ones
        run(compose_config([*SET_RUN, "evaluate.objects={split: train, indices: [5, 7]}"]), tmp_path / "overlap")


def test_a_geometry_dataset_without_its_surfaces_is_a_one_line_error(tmp_path: Path) -> None:
    run(compose_config([*SET_RUN[:-1], "object.indices=[4,5]", "stage=collect"]), tmp_path / "collect")
    train = [*SET_RUN[:-1], "object.indices=[4,5]", "stage=train", f"train.dataset={tmp_path / 'collect' / 'dataset.parquet'}"]
    surfaces = sorted((tmp_path / "collect" / "surfaces").iterdir())
    surfaces[0].write_bytes(surfaces[0].read_bytes()[:200])  # cut short: no longer a readable file
    with pytest.raises(ConfigError, match=r"train\.dataset=.*random_4\.npz.*a readable surface file"):
        run(compose_config(train), tmp_path / "damaged")
    for surface in surfaces:
        surface.unlink()
    with pytest.raises(ConfigError, match=r"train\.dataset.*surfaces"):
        run(compose_config(train), tmp_path / "train")

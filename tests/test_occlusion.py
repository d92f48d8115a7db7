"""What a camera could not see: space behind the surface seen is hidden, space beside or before it is not, and the
occlusion features tell a finger closing on the far side of an object from one closing beside it."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from conftest import compose_config
from graspexp.core.errors import ConfigError
from graspexp.core.geometry import matrix_to_quaternion
from graspexp.learn.features import TCP_COLUMNS
from graspexp.learn.geometry import OCCLUSION, Surface, score_grasps, surface_step, with_surface_columns
from graspexp.learn.models import save_model
from graspexp.learn.occlusion import Occlusion
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.sim.grippers.hand import HandGeometry

HAND = HandGeometry(0.08, 0.04, (0.0, 1.0, 0.0))  # closes along the TCP's y
EYE = np.array([0.0, -0.6, 0.3])  # a side view from -y, looking down about 27 degrees


def _wall(spacing: float, noise: float = 0.0) -> np.ndarray:
    """Points on the square x, z in [-5, 5] cm at y = 0, `spacing` apart, their y jittered by `noise` (m)."""
    side = np.arange(-0.05, 0.05 + 1e-9, spacing)
    x, z = np.meshgrid(side, side)
    points = np.c_[x.ravel(), np.zeros(x.size), z.ravel()]
    points[:, 1] += np.random.default_rng(0).normal(0.0, noise, len(points))
    return points


def test_space_behind_a_seen_surface_is_hidden_and_space_before_or_beside_it_is_not() -> None:
    wall = _wall(0.002, noise=0.0005)  # a camera's voxel size and noise: no holes between its points
    behind = np.c_[np.random.default_rng(1).uniform(-0.03, 0.03, (200, 1)), np.full((200, 1), 0.01),
                   np.random.default_rng(2).uniform(-0.03, 0.03, (200, 1))]
    front = behind * [1.0, -1.0, 1.0]
    beside = behind + [0.1, 0.0, 0.0]
    seen = Occlusion(wall, np.array([[0.0, -0.6, 0.0]]))
    assert seen.hidden(behind).all() and not seen.hidden(front).any() and not seen.hidden(beside).any()
    both = Occlusion(wall, np.array([[0.0, -0.6, 0.0], [0.0, 0.6, 0.0]]))  # a second view from the far side
    assert not both.hidden(behind).any()


def _view_of_box(size: tuple[float, float, float]) -> Surface:
    """The faces of a box centred on the origin that face EYE, sampled at 2 mm: a clean side view of it."""
    half = np.asarray(size) / 2.0
    points, normals = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            normal = np.zeros(3)
            normal[axis] = sign
            if normal @ (EYE - normal * half) <= 0:
                continue
            others = [a for a in range(3) if a != axis]
            grid = np.meshgrid(*(np.arange(-half[a], half[a] + 1e-9, 0.002) for a in others))
            face = np.zeros((grid[0].size, 3))
            face[:, others[0]], face[:, others[1]], face[:, axis] = grid[0].ravel(), grid[1].ravel(), sign * half[axis]
            points.append(face)
            normals.append(np.broadcast_to(normal, face.shape))
    return Surface(np.vstack(points), np.vstack(normals), np.array([0.0, 0.0, 1.0]), EYE[None])


def _top_down(yaw: float) -> list[float]:
    """A TCP above the box's middle, its z down, its closing axis (y) turned `yaw` about the vertical."""
    down = np.diag([1.0, -1.0, -1.0])
    turn = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    return [0.0, 0.0, 0.01, *matrix_to_quaternion(turn @ down)]


def test_occlusion_features_tell_a_finger_closing_on_the_unseen_side_from_fingers_closing_beside() -> None:
    features = FEATURES.build({"type": "geometry", "source": "view", "occlusion": True}, hand=HAND)
    step = surface_step(features)
    rows = pd.DataFrame([_top_down(0.0), _top_down(np.pi / 2)], columns=TCP_COLUMNS).assign(object="box")
    described = with_surface_columns(rows, step, {"box": _view_of_box((0.05, 0.03, 0.04))})
    along, across = (described[[f"surface_{name}" for name in OCCLUSION]].to_numpy()[i] for i in (0, 1))
    names = dict(zip(OCCLUSION, range(len(OCCLUSION))))
    # Closing along the view: one finger's lower part lands in the box's shadow, the other finger before the box.
    assert max(along[names["hidden_plus"]], along[names["hidden_minus"]]) > 0.2
    assert min(along[names["hidden_plus"]], along[names["hidden_minus"]]) == 0.0
    assert along[names["view_closing"]] > 0.85 and across[names["view_closing"]] < 0.05
    # Closing across it: both fingers beside the box, in space the camera saw empty; only its inside is hidden.
    assert across[names["hidden_plus"]] == across[names["hidden_minus"]] == 0.0
    assert 0.0 < across[names["hidden_between"]] < 1.0
    ray = ([0.0, 0.0, 0.01] - EYE) / np.linalg.norm([0.0, 0.0, 0.01] - EYE)
    assert along[names["view_approach"]] == pytest.approx(across[names["view_approach"]]) == pytest.approx(-ray[2])
    assert len(step.names()) == 11 + 5 + 3 * 36


def test_occlusion_needs_a_view_and_its_viewpoints(tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"features\.occlusion=True.*features\.source=view"):
        FEATURES.build({"type": "geometry", "occlusion": True}, hand=HAND)
    features = FEATURES.build({"type": "geometry", "source": "view", "occlusion": True, "resolution": 4}, hand=HAND)
    step = surface_step(features)
    view = _view_of_box((0.05, 0.03, 0.04))
    unseen = Surface(view.points, view.normals, view.up)  # a views/ file written before viewpoints were kept
    with pytest.raises(ConfigError, match=r"(?s)features\.occlusion=True.*collect the dataset again"):
        step.describe(np.array([_top_down(0.0)]), unseen)
    rows = pd.DataFrame([_top_down(yaw) for yaw in np.linspace(0, np.pi, 8)], columns=TCP_COLUMNS).assign(object="box")
    data = with_surface_columns(rows, step, {"box": view})
    tunable = CLASSIFIERS.build({**dict(compose_config([]).classifier), "grid": [{}]}, features=features, seed=0)
    path = save_model(tunable.pipeline.fit(data, np.arange(8) % 2 == 0), tmp_path / "model.skops")
    with pytest.raises(ConfigError, match=r"viewpoint=None.*features\.occlusion=true"):
        score_grasps(path, rows, view.points, view.normals)
    scores = score_grasps(path, rows, view.points, view.normals, viewpoint=EYE)
    assert scores.shape == (8,) and np.isfinite(scores).all()
    with pytest.raises(ConfigError, match=r"viewpoint=\[0\.0, -0\.6\].*\(k, 3\) array for k views"):
        score_grasps(path, rows, view.points, view.normals, viewpoint=[0.0, -0.6])
    both = Surface.checked(view.points, view.normals, viewpoint=[EYE, EYE * [1.0, -1.0, 1.0]])  # and from behind
    one, two = (step.describe(np.array([_top_down(0.0)]), surface)[0, 11:14] for surface in (view, both))
    assert one[1:].max() > 0.2 and (two[1:] == 0.0).all()  # the far finger's space is seen from the second camera
    assert two[0] < one[0]  # and the box's inside only where its seen top hides it from both

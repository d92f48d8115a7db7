"""Feature sets: how the grasp pose a dataset row records becomes the numbers a classifier learns from.

Each set is the first step of a model's pipeline, a ColumnTransformer that selects the raw dataset
columns it reads and computes its features from them, so a saved model takes dataset rows as they are.

`pose` is the report's six: the TCP position (m) and roll, pitch, yaw (rad) in the object frame. Euler
angles jump from +pi to -pi (wrap-around) and at pitch +-pi/2 two of them turn about the same axis
(gimbal lock), so nearly equal grasps can look far apart. `rotation` and `grasp` read the TCP quaternion
instead and describe the orientation by the first two columns of its rotation matrix: continuous and
unique for every rotation, and the same for q and -q (Zhou et al., "On the continuity of rotation
representations in neural networks", CVPR 2019). `symmetric` adds what an object with n-fold symmetry
about its vertical axis makes of a grasp: the cube looks the same every 90 degrees, so a grasp's success
depends on its closing direction's azimuth modulo 90 degrees, which trees find hard to carve out of
sines and cosines of the plain angle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.compose import ColumnTransformer

from graspexp.core.geometry import rotate, rotation_matrices
from graspexp.core.settings import Spec
from graspexp.dataset import POSE_COLUMNS, QUATERNION_COLUMNS
from graspexp.learn.registries import FEATURES

TCP_COLUMNS = ["rel_x", "rel_y", "rel_z", *QUATERNION_COLUMNS]

POSITION_NAMES = ["rel_x", "rel_y", "rel_z"]
ROTATION_NAMES = ["x_axis_x", "x_axis_y", "x_axis_z", "y_axis_x", "y_axis_y", "y_axis_z"]
GEOMETRY_NAMES = ["approach_x", "approach_y", "approach_z", "approach_angle", "tcp_distance", "approach_offset",
                  "approach_depth"]
FOLDED_VECTORS = ["tcp", "x_axis", "y_axis", "approach"]


def approach_directions(frame: pd.DataFrame) -> np.ndarray:
    """(n, 3) unit approach directions (the TCP z axis, gripper towards object) in the object frame.

    From roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll), PyBullet's convention), which every dataset
    has; a direction is continuous in them, so wrap-around does not matter here.
    """
    roll, pitch, yaw = (frame[column].to_numpy(dtype=float) for column in ("roll", "pitch", "yaw"))
    return np.stack([np.cos(yaw) * np.sin(pitch) * np.cos(roll) + np.sin(yaw) * np.sin(roll),
                     np.sin(yaw) * np.sin(pitch) * np.cos(roll) - np.cos(yaw) * np.sin(roll),
                     np.cos(pitch) * np.cos(roll)], axis=1)


def approach_angles(directions: np.ndarray,
                    rest_rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Polar angle (rad, 0 = straight down) and azimuth (rad, of the side the gripper comes from) of
    object-frame directions, measured in the world's axes for the object resting in `rest_rpy`."""
    d = rotate(directions, rest_rpy)
    return np.arccos(np.clip(-d[:, 2], -1.0, 1.0)), np.arctan2(-d[:, 1], -d[:, 0])


class GraspFeatures(TransformerMixin, BaseEstimator):
    """TCP position (m) and orientation (the first two rotation-matrix columns) from the TCP_COLUMNS;
    with `geometry`, also the approach direction, its angle to the vertical (rad), the TCP's
    distance to the object-frame origin (m), and that origin's offset from the approach line and depth
    along it (m), which a tree cannot easily compute from the coordinates. With `symmetry` n > 1, also,
    for the TCP position, its x and y axes and the approach direction, the horizontal part folded by the
    object's n-fold symmetry: r cos(n a), r sin(n a) for the part's length r and azimuth a, the same for
    grasps n-th of a turn apart, and continuous (0 for a vertical vector, whose azimuth means nothing).
    The vertical is the world's at rest: `rest_rpy` is the orientation the object rests in (the duck's
    own frame has y up, so its frame's z axis is horizontal)."""

    def __init__(self, geometry: bool = True, symmetry: int = 1,
                 rest_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.geometry = geometry
        self.symmetry = symmetry
        self.rest_rpy = rest_rpy

    def fit(self, X: Any, y: Any = None) -> GraspFeatures:
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def transform(self, X: Any) -> np.ndarray:
        values = np.asarray(X, dtype=float)
        if values.ndim != 2 or values.shape[1] != len(TCP_COLUMNS):
            raise ValueError(f"GraspFeatures takes the columns {TCP_COLUMNS}, got an array of shape {values.shape}")
        position, rotation = values[:, :3], rotation_matrices(values[:, 3:])
        rest = getattr(self, "rest_rpy", (0.0, 0.0, 0.0))  # a model saved before rest_rpy measured from frame z
        parts = [position, rotation[:, :, 0], rotation[:, :, 1]]
        if self.geometry:
            approach = rotation[:, :, 2]
            depth = np.einsum("ij,ij->i", -position, approach)  # how far along the approach the origin lies
            offset = np.linalg.norm(-position - depth[:, None] * approach, axis=1)
            parts += [approach, approach_angles(approach, rest)[0][:, None], np.linalg.norm(position, axis=1)[:, None],
                      offset[:, None], depth[:, None]]
        if self.symmetry > 1:
            for vector in (position, rotation[:, :, 0], rotation[:, :, 1], rotation[:, :, 2]):
                upright = rotate(vector, rest)
                length, azimuth = np.hypot(upright[:, 0], upright[:, 1]), np.arctan2(upright[:, 1], upright[:, 0])
                parts += [(length * np.cos(self.symmetry * azimuth))[:, None],
                          (length * np.sin(self.symmetry * azimuth))[:, None]]
        return np.hstack(parts)

    def get_feature_names_out(self, input_features: Any = None) -> np.ndarray:
        names = POSITION_NAMES + ROTATION_NAMES + (GEOMETRY_NAMES if self.geometry else [])
        if self.symmetry > 1:
            names += [f"{vector}_folded_{part}" for vector in FOLDED_VECTORS for part in ("cos", "sin")]
        return np.array(names, dtype=object)


def select_columns(columns: Sequence[str], transformer: Any = "passthrough") -> ColumnTransformer:
    """The pipeline's first step: read `columns` of a dataset row, drop the rest, apply `transformer`."""
    return ColumnTransformer([("features", transformer, list(columns))], remainder="drop",
                             verbose_feature_names_out=False)


def input_columns(select: ColumnTransformer) -> list[str]:
    """The dataset columns a feature set reads."""
    return [column for _, _, columns in select.transformers for column in columns]


@FEATURES.register("pose")
def pose() -> ColumnTransformer:
    """The report's six: rel_x, rel_y, rel_z (m) and roll, pitch, yaw (rad), in the object frame."""
    return select_columns(POSE_COLUMNS)


@FEATURES.register("rotation")
def rotation() -> ColumnTransformer:
    """Position (m) and the 6D rotation (two rotation-matrix columns): no wrap-around, no gimbal lock."""
    return select_columns(TCP_COLUMNS, GraspFeatures(geometry=False))


@FEATURES.register("grasp")
def grasp(rest_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> ColumnTransformer:
    """`rotation` plus the approach direction, its angle to the vertical (of an object resting in
    `rest_rpy`, rad: given by the job, which knows how the object rests) and the TCP's offsets from the object."""
    return select_columns(TCP_COLUMNS, GraspFeatures(geometry=True, rest_rpy=_angles(rest_rpy)))


@dataclass(frozen=True, kw_only=True)
class SymmetricParameters:
    symmetry: Annotated[int, Spec("the object's n-fold symmetry about its vertical", ge=1)]


@FEATURES.register("symmetric")
def symmetric(rest_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0), **parameters: Any) -> ColumnTransformer:
    """`grasp` plus the grasp's directions folded by the object's `symmetry`-fold symmetry about its vertical."""
    p = SymmetricParameters(**parameters)
    features = GraspFeatures(geometry=True, symmetry=p.symmetry, rest_rpy=_angles(rest_rpy))
    return select_columns(TCP_COLUMNS, features)


symmetric.Parameters = SymmetricParameters  # type: ignore[attr-defined]


def _angles(rpy: Sequence[float]) -> tuple[float, float, float]:
    """Plain floats: a config's list would be saved inside the model (and sklearn's clone needs the value
    the estimator was given, so the estimator cannot convert it itself)."""
    roll, pitch, yaw = map(float, rpy)
    return roll, pitch, yaw

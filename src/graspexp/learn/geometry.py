"""Scoring a grasp from the object's geometry near the hand, so one model scores grasps on objects it never saw.

The pose feature sets learn one object's map from TCP pose to success; on another object the same pose means
nothing. `features=geometry` describes a grasp by what the hand would hold: the object's surface points
expressed in the hand's frame, the way GPD does (ten Pas et al., "Grasp Pose Detection in Point Clouds", IJRR
2017), summarised at low resolution. The hand's frame is the TCP's: z along the approach, `closing_axis` along
which the fingers close (TCP x for a hand without one), and their cross product. In it:

- three occupancy images (closing x approach, closing x across, across x approach) of a box around the closing
  region, `resolution` cells a side: which cells hold surface points (collisions and the object's shape);
- scalars: the object's width along the closing axis between the fingers and the offset of its middle from
  the TCP, the share of the surface between the fingers and inside each open finger's volume, how well the
  surface normals at the two contacts face the fingers, how far the nearest point between the fingers lies
  along the approach, the TCP's height above the ground, the approach's angle to the vertical and the
  closing axis' tilt from the horizontal;
- with `occlusion` (a view's cloud), what the camera could not see (graspexp.learn.occlusion): the share of the
  closing region and of each open finger's volume hidden behind the surface seen, and how the closing axis and the
  approach lie against the camera's ray, since a finger that closes on the far side of an object meets surface
  the cloud never showed.

Everything is measured relative to the hand, or to `up` (the world's vertical in the object's frame as it
rests), so it does not change when the object and the hand move together, and it changes with the object.
An object's surface travels with its dataset (`surfaces/<object>.npz` beside dataset.parquet), and with a camera
(`camera=side`, graspexp.sim.camera) what the camera saw of it (`views/<object>.npz`): `source` says which of the
two clouds the features read, the whole surface (knowledge no robot has) or the view. Learning never imports the
simulator, and a notebook scores grasps on a point cloud it brings, a real sensor's, with `score_grasps`.
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.compose import ColumnTransformer

from graspexp.core.clouds import NORMAL_NEIGHBOURS, estimated_normals
from graspexp.core.errors import ConfigError
from graspexp.core.files import atomic_write
from graspexp.core.geometry import quaternion_from_euler, rotation_matrices
from graspexp.core.settings import Spec
from graspexp.dataset import SURFACE_PREFIX
from graspexp.learn.evaluation import success_probability
from graspexp.learn.features import TCP_COLUMNS, select_columns
from graspexp.learn.models import model_pipeline
from graspexp.learn.occlusion import Occlusion
from graspexp.learn.registries import FEATURES

SURFACES = "surfaces"  # the folder beside a dataset holding one `<object>.npz` per object: its full surface
VIEWS = "views"  # the same for what the camera saw of each object
SOURCES = {"surface": SURFACES, "view": VIEWS}  # features.source -> the folder its clouds are in
SCALARS = ["width", "centring", "between", "finger_plus", "finger_minus", "facing_plus", "facing_minus", "nearest",
           "tcp_height", "approach_angle", "closing_tilt"]
OCCLUSION = ["hidden_between", "hidden_plus", "hidden_minus", "view_closing", "view_approach"]
IMAGES = ("closing_approach", "closing_across", "across_approach")
BATCH = 64  # grasps transformed at once: (BATCH, points, 3) floats stay small for large clouds
CONTACT_BAND = 0.003  # m: the points this close to a side's outermost one are that side's contact
SAMPLES = {"between": (6, 3, 4), "finger": (2, 3, 4)}  # points along closing, across, approach tested for being hidden


@dataclass(frozen=True)
class Surface:
    """An object's surface as a hand meets it: `points` (n, 3, m) and unit outward `normals` (n, 3) in the frame
    its grasps are given in, `up`, the world's vertical in that frame (the ground lies below the lowest point), and
    for a camera's cloud the `viewpoints` (k, 3) it was seen from, in that frame (none for a full surface)."""

    points: np.ndarray
    normals: np.ndarray
    up: np.ndarray
    viewpoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @classmethod
    def checked(cls, points: Any, normals: Any = None, up: Sequence[float] = (0.0, 0.0, 1.0),
                key: str = "points", viewpoint: Any = None) -> Surface:
        """A surface from what a caller brings: normals estimated from the points' neighbours when not given,
        facing `viewpoint` (where a camera saw them from: (3,), or (k, 3) for k views, each point facing the
        nearest) or else away from the cloud's centre."""
        cloud = np.asarray(points, dtype=float)
        if cloud.ndim != 2 or cloud.shape[1] != 3 or len(cloud) < NORMAL_NEIGHBOURS:
            raise ConfigError(key, f"an array of shape {cloud.shape}",
                              f"surface points as an (n, 3) array in metres, n >= {NORMAL_NEIGHBOURS}")
        if not np.isfinite(cloud).all():
            raise ConfigError(key, "an array holding NaN or infinity", "finite surface points (m)")
        eyes = np.zeros((0, 3)) if viewpoint is None else np.atleast_2d(np.asarray(viewpoint, dtype=float))
        if eyes.ndim != 2 or eyes.shape[1] != 3 or not np.isfinite(eyes).all():
            raise ConfigError("viewpoint", np.asarray(viewpoint).tolist(), "the sensor's position [x, y, z] in the "
                              "cloud's frame (m), a (k, 3) array for k views, or None")
        if normals is None:
            nearest = np.linalg.norm(cloud[:, None] - eyes[None], axis=2).argmin(axis=1) if len(eyes) else None
            facing = estimated_normals(cloud, None if nearest is None else eyes[nearest])
        else:
            facing = np.asarray(normals, dtype=float)
            if facing.shape != cloud.shape or not np.isfinite(facing).all():
                raise ConfigError("normals", f"an array of shape {facing.shape}",
                                  f"one finite normal per point, shape {cloud.shape}, or None to estimate them")
            facing = facing / np.maximum(np.linalg.norm(facing, axis=1, keepdims=True), 1e-12)
        vertical = np.asarray(up, dtype=float)
        if vertical.shape != (3,) or not np.linalg.norm(vertical) > 0:
            raise ConfigError("up", list(np.ravel(vertical)), "the world's vertical as a non-zero [x, y, z]")
        return cls(cloud, facing, vertical / np.linalg.norm(vertical), eyes)

    @classmethod
    def at_rest(cls, points: np.ndarray, normals: np.ndarray, rest_rpy: Sequence[float]) -> Surface:
        """An object's surface in its own frame, resting in `rest_rpy`: the world's vertical is R(rest)^T z."""
        rotation = rotation_matrices(np.array([quaternion_from_euler(tuple(rest_rpy))]))[0]
        return cls(np.asarray(points, dtype=float), np.asarray(normals, dtype=float), rotation[2].copy())

    @classmethod
    def in_frame(cls, points: np.ndarray, normals: np.ndarray, position: Sequence[float],
                 orientation: Sequence[float], viewpoints: np.ndarray) -> Surface:
        """World points and normals seen from world `viewpoints` (k, 3) expressed in the frame at `position` and
        `orientation` (x, y, z, w): an object's, as its grasps are recorded."""
        rotation = rotation_matrices(np.array([orientation], dtype=float))[0]
        origin = np.asarray(position, float)
        return cls((np.asarray(points, float) - origin) @ rotation, np.asarray(normals, float) @ rotation,
                   rotation[2].copy(), (np.asarray(viewpoints, float).reshape(-1, 3) - origin) @ rotation)

    def save(self, path: Path, **extra: np.ndarray) -> Path:
        """The surface as an .npz file, with `extra` arrays beside it (a view's depth images) that `load` skips."""
        def write(tmp: Path) -> None:
            with tmp.open("wb") as file:
                seen_from = {"viewpoints": self.viewpoints} if len(self.viewpoints) else {}  # a surface's file as ever
                np.savez_compressed(file, points=self.points, normals=self.normals, up=self.up, **seen_from, **extra)

        return atomic_write(path, write)

    @classmethod
    def load(cls, path: Path, key: str = "train.dataset") -> Surface:
        """A surface file as `save` writes it; a damaged one is a ConfigError naming `key` (the input it came with)."""
        try:
            with np.load(path, allow_pickle=False) as data:  # a file written before viewpoints were kept has none
                viewpoints = data["viewpoints"] if "viewpoints" in data.files else np.zeros((0, 3))
                return cls(np.asarray(data["points"], dtype=float), np.asarray(data["normals"], dtype=float),
                           np.asarray(data["up"], dtype=float), np.asarray(viewpoints, dtype=float).reshape(-1, 3))
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
            raise ConfigError(key, str(path), "a readable surface file (points, normals and up, as a collection "
                              f"writes it) beside the dataset ({type(error).__name__}: {error})",
                              "collect the dataset again, or train with a pose feature set") from error


def surface_path(folder: Path, obj: str, source: str = "surface") -> Path:
    """Where the cloud of `obj` that features of `source` read lies beside a dataset in `folder`."""
    return folder / SOURCES[source] / f"{obj}.npz"


def load_surfaces(folder: Path, objects: Sequence[str], key: str, source: str = "surface") -> dict[str, Surface]:
    """The clouds of `objects` (`source`: their surfaces, or the camera's views) beside a dataset; a missing one is
    a ConfigError."""
    missing = [obj for obj in objects if not surface_path(folder, obj, source).is_file()]
    if missing:
        hint = "collect it with a camera (e.g. camera=side)" if source == "view" else \
            "collect it again, or use a pose feature set"
        raise ConfigError(key, str(folder), f"a dataset with its objects' {source} clouds beside it "
                          f"({SOURCES[source]}/<object>.npz); missing for {sorted(missing)[:5]}", hint)
    return {obj: Surface.load(surface_path(folder, obj, source), key) for obj in objects}


class SurfaceFeatures(TransformerMixin, BaseEstimator):
    """The geometry feature set's first step. It passes on the `surface_*` columns (`with_surface_columns` computes
    them from a surface before the model sees the rows, once, not in every fold) and holds how they are made: the
    hand's `max_opening` (m), `finger_depth` (m) and `closing_axis`, the images' `resolution`, whether to make the
    `images` at all, the `source` of the cloud they are computed from (`surface` or `view`) and whether to add
    what its camera could not see (`occlusion`)."""

    def __init__(self, max_opening: float = 0.08, finger_depth: float = 0.04,
                 closing_axis: tuple[float, float, float] | None = (0.0, 1.0, 0.0), resolution: int = 6,
                 images: bool = True, source: str = "surface", occlusion: bool = False) -> None:
        self.max_opening = max_opening
        self.finger_depth = finger_depth
        self.closing_axis = closing_axis
        self.resolution = resolution
        self.images = images
        self.source = source
        self.occlusion = occlusion

    def names(self) -> list[str]:
        """The columns, in order: the scalars (the occlusion ones among them if asked), then each image's cells row
        by row."""
        cells = [f"{image}_{i}_{j}" for image in IMAGES for i in range(self.resolution)
                 for j in range(self.resolution)] if self.images else []
        return [SURFACE_PREFIX + name for name in SCALARS + (OCCLUSION if self.occludes else []) + cells]

    @property
    def occludes(self) -> bool:
        """`occlusion`, False for a model saved before it was a parameter."""
        return bool(getattr(self, "occlusion", False))

    def fit(self, X: Any, y: Any = None) -> SurfaceFeatures:
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def transform(self, X: Any) -> np.ndarray:
        values = np.asarray(X, dtype=float)
        if values.ndim != 2 or values.shape[1] != len(self.names()):
            raise ValueError(f"SurfaceFeatures takes the {len(self.names())} columns {self.names()[:3]}..., got an "
                             f"array of shape {values.shape}")
        return values

    def get_feature_names_out(self, input_features: Any = None) -> np.ndarray:
        return np.array(self.names(), dtype=object)

    def describe(self, grasps: pd.DataFrame | np.ndarray, surface: Surface) -> np.ndarray:
        """(n, len(names())) features of grasps given as TCP poses (rel_x, rel_y, rel_z, qx, qy, qz, qw) in the
        surface's frame."""
        poses = np.asarray(grasps[TCP_COLUMNS] if isinstance(grasps, pd.DataFrame) else grasps, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != len(TCP_COLUMNS):
            raise ConfigError("grasps", f"an array of shape {poses.shape}",
                              f"one TCP pose per row: {', '.join(TCP_COLUMNS)} (m, quaternion x, y, z, w)")
        features = np.full((len(poses), len(self.names())), np.nan)  # NaN for a pose that is not (an unstable trial's)
        finite = np.flatnonzero(np.isfinite(poses).all(axis=1))
        occlusion = self._occlusion(surface) if self.occludes and len(finite) else None
        for start in range(0, len(finite), BATCH):
            features[finite[start:start + BATCH]] = self._batch(poses[finite[start:start + BATCH]], surface, occlusion)
        return features

    def _reach(self) -> tuple[tuple[float, float], float, tuple[float, float]]:
        """Where the hand holds, in its frame: along the closing axis the open half-width and the open fingers' outer
        edge (each finger's volume lies between the two), the fingers' half-width across, and the range along the
        approach (the TCP at 0: from a finger depth behind it to half of one beyond). `_batch` and `_unseen` both
        read it, so the volumes the features count points in are the ones tested for being hidden."""
        half, depth = self.max_opening / 2.0, self.finger_depth
        return (half, half + depth / 2.0), depth / 2.0, (-depth, depth / 2.0)

    def _occlusion(self, surface: Surface) -> Occlusion:
        if not len(surface.viewpoints):
            raise ConfigError("features.occlusion", True, "a cloud seen by a camera from known viewpoints: "
                              "features.source=view on views collected with their viewpoints, or score_grasps' "
                              "viewpoint", "collect the dataset again (its views/ files are older than viewpoints)")
        return Occlusion(surface.points, surface.viewpoints)

    def _batch(self, poses: np.ndarray, surface: Surface, occlusion: Occlusion | None) -> np.ndarray:
        rotation = rotation_matrices(poses[:, 3:])  # columns: the TCP's axes in the surface's frame
        closing = np.asarray(self.closing_axis if self.closing_axis is not None else (1.0, 0.0, 0.0))
        hand_axes = np.stack([closing, np.cross([0.0, 0.0, 1.0], closing), [0.0, 0.0, 1.0]])  # closing, across, approach
        axes = np.einsum("nij,kj->nki", rotation, hand_axes)  # (n, 3 hand axes, 3): in the surface's frame
        local = np.einsum("nmj,nkj->nmk", surface.points[None] - poses[:, None, :3], axes)  # (n, m, 3)
        facing = np.einsum("mj,nj->nm", surface.normals, axes[:, 0])  # normals along the closing axis
        (half, outer), side, (low, high) = self._reach()
        depth = self.finger_depth
        u, v, w = local[..., 0], local[..., 1], local[..., 2]
        column = (np.abs(v) <= side) & (w >= low) & (w <= high)  # the fingers' sweep, any u
        between = column & (np.abs(u) <= half)
        plus, minus = column & (u > half) & (u <= outer), column & (u < -half) & (u >= -outer)
        count = float(len(surface.points))
        held = between.any(axis=1)
        high = np.where(held, np.where(between, u, -np.inf).max(axis=1), 0.0)
        low = np.where(held, np.where(between, u, np.inf).min(axis=1), 0.0)
        near_plus = between & (u >= high[:, None] - CONTACT_BAND)
        near_minus = between & (u <= low[:, None] + CONTACT_BAND)
        heights = surface.points @ surface.up
        scalars = np.column_stack([
            high - low,
            (high + low) / 2.0,
            between.sum(axis=1) / count,
            plus.sum(axis=1) / count,
            minus.sum(axis=1) / count,
            _mean_where(facing, near_plus),
            _mean_where(-facing, near_minus),
            np.clip(np.where(between, w, np.inf).min(axis=1), -2.0 * depth, 2.0 * depth),
            poses[:, :3] @ surface.up - heights.min(),
            np.arccos(np.clip(-axes[:, 2] @ surface.up, -1.0, 1.0)),
            np.arcsin(np.clip(np.abs(axes[:, 0] @ surface.up), 0.0, 1.0)),
        ])
        if occlusion is not None:
            scalars = np.hstack([scalars, self._unseen(poses, axes, occlusion)])
        if not self.images:
            return scalars
        box = (half * 1.5, depth, depth)  # half-extents along closing, across and approach
        inside = (np.abs(local) <= np.asarray(box)).all(axis=2)
        images = [_occupancy(local[..., a], local[..., b], box[a], box[b], inside, self.resolution)
                  for a, b in ((0, 2), (0, 1), (1, 2))]
        return np.hstack([scalars, *images])

    def _unseen(self, poses: np.ndarray, axes: np.ndarray, occlusion: Occlusion) -> np.ndarray:
        """(n, 5): the hidden share of the closing region and of each open finger's volume (sampled on a grid), the
        closing axis against the views' rays (|cos|, least over the views: 1 when every camera looks along it, so
        one finger closes on a side none saw) and the approach along them (cos, most over the views: 1 when the
        hand comes from a camera's side)."""
        (half, outer), side, approach = self._reach()
        across = (-side, side)
        regions = [((-half, half), SAMPLES["between"]), ((half, outer), SAMPLES["finger"]),
                   ((-outer, -half), SAMPLES["finger"])]
        shares = []
        for closing, counts in regions:
            grid = np.stack(np.meshgrid(*(np.linspace(low, high, count) for (low, high), count in
                                          zip((closing, across, approach), counts)), indexing="ij"), -1).reshape(-1, 3)
            shares.append(occlusion.hidden(poses[:, None, :3] + grid @ axes).mean(axis=1))
        rays = occlusion.rays(poses[:, :3])  # (views, n, 3)
        closing_along = np.abs(np.einsum("vnj,nj->vn", rays, axes[:, 0])).min(axis=0)
        approach_along = np.einsum("vnj,nj->vn", rays, axes[:, 2]).max(axis=0)
        return np.column_stack([*shares, closing_along, approach_along])


def _mean_where(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Each row's mean of `values` where `mask` holds; 0 for a row where it never does."""
    counts = mask.sum(axis=1)
    return np.where(counts > 0, np.where(mask, values, 0.0).sum(axis=1) / np.maximum(counts, 1), 0.0)


def _occupancy(first: np.ndarray, second: np.ndarray, first_half: float, second_half: float, inside: np.ndarray,
               resolution: int) -> np.ndarray:
    """(n, resolution^2) 0/1 cells of the box's projection on two of its axes (coordinates `first` and `second`,
    half-extents `first_half`, `second_half`) that hold a point `inside` the box."""
    i, j = (np.clip(((np.clip(values, -half, half) + half) / (2 * half) * resolution).astype(int), 0, resolution - 1)
            for values, half in ((first, first_half), (second, second_half)))
    cells = np.zeros((len(inside), resolution * resolution))
    rows = np.broadcast_to(np.arange(len(inside))[:, None], inside.shape)
    cells[rows[inside], (i * resolution + j)[inside]] = 1.0
    return cells


def cloud_source(step: SurfaceFeatures, override: str | None = None) -> str:
    """The cloud a geometry step reads: `override` (evaluate.source), else the one it was trained on (a model saved
    before cameras: the surface)."""
    return override or getattr(step, "source", "surface")


def surface_step(model_or_features: Any) -> SurfaceFeatures | None:
    """The SurfaceFeatures a geometry model or feature set holds (None for a pose one)."""
    pipeline = model_pipeline(model_or_features)
    select = pipeline.steps[0][1] if hasattr(pipeline, "steps") else pipeline
    if not isinstance(select, ColumnTransformer):
        return None
    transformers = getattr(select, "transformers_", select.transformers)
    return next((step for _, step, _ in transformers if isinstance(step, SurfaceFeatures)), None)


def with_surface_columns(rows: pd.DataFrame, step: SurfaceFeatures, surfaces: Mapping[str, Surface]) -> pd.DataFrame:
    """`rows` with the `surface_*` columns of `step`, each row described on the surface of its `object`."""
    features = np.zeros((len(rows), len(step.names())))
    for obj, index in rows.groupby("object", sort=False).indices.items():
        features[index] = step.describe(rows.iloc[index], surfaces[str(obj)])
    return pd.concat([rows.reset_index(drop=True), pd.DataFrame(features, columns=step.names())], axis=1)


REACH = 20.0  # a cloud more than this many hand openings across, or a TCP that far off it: not metres, or not its frame
MIN_REACH = 2.0  # m, whatever the hand


def score_grasps(model: Any, grasps: pd.DataFrame | np.ndarray, points: Any, normals: Any = None,
                 up: Sequence[float] = (0.0, 0.0, 1.0), viewpoint: Any = None) -> np.ndarray:
    """Success probabilities of `grasps` on a point cloud, by a saved geometry model (a `load_model(path)`, or the
    path itself).

    `grasps`: TCP poses, a DataFrame with rel_x, rel_y, rel_z, qx, qy, qz, qw or an (n, 7) array, in the frame
    of `points` ((m, 3), metres, on the object's surface: a sensor's cloud cropped to it, say). `normals` (m, 3)
    face outwards; None estimates them, facing `viewpoint` (the sensor's position in that frame, or (k, 3) for k
    views) when given. A model trained with `features.occlusion=true` needs `viewpoint`: what lies behind the cloud
    seen from there is hidden.
    `up` is the world's vertical in that frame. No simulator is involved. A cloud or grasps far larger than the
    hand reaches (in millimetres, say) are a ConfigError naming the unit.
    """
    if isinstance(model, (str, Path)):
        from graspexp.learn.models import load_model

        model = load_model(model)
    step = surface_step(model)
    if step is None:
        raise ConfigError("model", type(model_pipeline(model)).__name__, "a model trained with features=geometry",
                          "a pose model scores the object it was trained on: give it dataset rows")
    if step.occludes and viewpoint is None:
        raise ConfigError("viewpoint", None, "the sensor's position in the cloud's frame (m): the model was trained "
                          "with features.occlusion=true and reads what the sensor could not see")
    surface = Surface.checked(points, normals, up, viewpoint=viewpoint)
    poses = np.asarray(grasps[TCP_COLUMNS] if isinstance(grasps, pd.DataFrame) else grasps, dtype=float)
    if poses.ndim == 2 and poses.shape[1] == len(TCP_COLUMNS) and not np.isfinite(poses).all():
        rows = np.flatnonzero(~np.isfinite(poses).all(axis=1))
        shown = ", ".join(map(str, rows[:5])) + (f" and {len(rows) - 5} more" if len(rows) > 5 else "")
        raise ConfigError("grasps", f"rows {shown} (NaN or infinity)", "finite TCP poses: a grasp with no pose has "
                          "no score", "drop those rows before scoring")
    _check_scale(surface.points, poses, step.max_opening)
    columns = pd.DataFrame(step.describe(poses, surface), columns=step.names())
    return success_probability(model, columns)


def _check_scale(cloud: np.ndarray, poses: np.ndarray, opening: float) -> None:
    """A ConfigError naming the unit unless the cloud and the grasps are of the hand's size, in metres: a cloud in
    millimetres scores 0 everywhere, as no surface is ever between the fingers."""
    reach = max(MIN_REACH, REACH * opening)
    across = float(np.ptp(cloud, axis=0).max())
    if across > reach:
        raise ConfigError("points", f"a cloud {across:.4g} across", f"points in metres, at most {reach:g} m across "
                          f"for a hand that opens {opening:g} m", "in millimetres? divide them by 1000")
    if poses.ndim == 2 and len(poses):
        low, high = cloud.min(axis=0), cloud.max(axis=0)
        off = float(np.linalg.norm(np.maximum(low - poses[:, :3], 0) + np.maximum(poses[:, :3] - high, 0), axis=1).max())
        if off > reach:
            raise ConfigError("grasps", f"a TCP {off:.4g} from the cloud", f"TCP positions in metres, in the cloud's "
                              f"frame, within {reach:g} m of it", "in millimetres? divide rel_x, rel_y, rel_z by 1000")


@dataclass(frozen=True, kw_only=True)
class GeometryParameters:
    resolution: Annotated[int, Spec("cells a side of each of the three occupancy images", ge=2, le=16)] = 6
    images: Annotated[bool, Spec("the occupancy images beside the scalars")] = True
    source: Annotated[str, Spec("the cloud the features are computed from: surface (the object's whole surface) or "
                                "view (what the camera saw: needs a camera, e.g. camera=side)",
                                choices=tuple(SOURCES))] = "surface"
    occlusion: Annotated[bool, Spec("source=view: five scalars more, of what the camera could not see: the hidden "
                                    "share of the closing region and of each finger's volume, the closing axis and "
                                    "the approach against the camera's ray")] = False


@FEATURES.register("geometry")
def geometry(hand: Any, **parameters: Any) -> ColumnTransformer:
    """The object's surface near the hand (the job gives its HandGeometry): scalars and occupancy images."""
    p = GeometryParameters(**parameters)
    if p.occlusion and p.source != "view":
        raise ConfigError("features.occlusion", True, "features.source=view: a full surface hides nothing",
                          "add features.source=view (and a camera), or drop features.occlusion")
    step = SurfaceFeatures(float(hand.max_opening), float(hand.finger_depth),
                           None if hand.closing_axis is None else tuple(map(float, hand.closing_axis)),
                           int(p.resolution), bool(p.images), str(p.source), bool(p.occlusion))
    return select_columns(step.names(), step)


geometry.Parameters = GeometryParameters  # type: ignore[attr-defined]

"""What a robot's depth camera sees of the object: rendered depth images, their noise, and the partial point cloud a
planner gets from them instead of the object's whole surface.

The camera is the one VGN and GIGA simulate (Breyer et al. 2020, Jiang et al. 2021): 640 x 480 pixels, fx = fy = 540,
the principal point in the middle, near 0.1 m and far 2.0 m, depth linearised from the z-buffer. `camera=side` is
GIGA's single view (0.6 m away, 60 degrees from the vertical), `camera=circle` VGN's six views at 30 degrees,
`camera=top` one view straight down, `camera=none` no camera: the planner reads the full surface as before.

Noise (`noise`): `gaussian` adds N(0, noise_std) to every pixel's depth; `dex` is GIGA's: the whole image's depth
times one Gamma(gamma_shape, 1/gamma_shape) factor and, with probability field_probability, a smooth Gaussian field
of std field_std drawn at 1/field_scale of the resolution and upsampled (cubic spline). The table is in the picture
(the ground, z = 0, where no object stands), noisy too; `calibrate` (on) rescales each image so the bare table near
the object lies at its known height, as a robot that knows its table can. Every draw comes from the
generator the caller gives (graspexp.sim.camera.view_rng: the run's seed and the object's name), so the same seed
gives the same cloud in any process.

Rendering is PyBullet's TinyRenderer in DIRECT mode (no display, no GPU), in a client of its own holding the object
at rest: the camera reads the scene, never steps a trial's world, so labels do not change with it.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
import pybullet as pb
import pybullet_data

from graspexp.core.clouds import estimated_normals, voxel_downsampled
from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.sim.engine import connect
from graspexp.sim.objects.object_type import ObjectInstance, ObjectType, Rest
from graspexp.sim.registries import CAMERAS

NOISES = ("none", "gaussian", "dex")
VIEW_STREAM = 2  # the random stream of the cameras' noise (grasps draw from 0, collection, and 1, evaluation)
GROUND_CLEARANCE = 0.001  # m: cloud points this close to the ground are the ground's, whatever the mask says


def view_rng(seed: int, obj: str) -> np.random.Generator:
    """The noise generator of object `obj`'s views: from the run's seed and the object's name alone."""
    return np.random.default_rng([seed, VIEW_STREAM, zlib.crc32(obj.encode())])


@dataclass(frozen=True)
class Observation:
    """What the camera's views give: `depth` (views, h, w) metres along each optical axis, noise included (0 where
    the object is not), `mask` (views, h, w) the object's pixels, `eyes` (views, 3) where each view was taken from,
    and the fused cloud: `points` (n, 3) and unit `normals` (n, 3) facing the camera, in the world frame. `target`
    is the point the views aim at, the object's centre: where a candidate's offset is measured from."""

    depth: np.ndarray
    mask: np.ndarray
    eyes: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    target: tuple[float, float, float]


@dataclass(frozen=True, kw_only=True)
class DepthCameraParameters:
    count: Annotated[int, Spec("views on a circle about the vertical through the object, fused by concatenation",
                               ge=1, le=36)] = 1
    distance: Annotated[float, Spec("from the camera to the object's centre", "m", gt="camera.near")] = 0.6
    polar_deg: Annotated[float, Spec("the views' angle from the vertical: 0 looks straight down", "deg", ge=0,
                                     le=85)] = 60.0
    azimuth_deg: Annotated[float, Spec("the first view's azimuth, from +x towards +y; the others follow at equal "
                                       "steps", "deg", ge=-360, le=360)] = -90.0
    width: Annotated[int, Spec("image width", "px", ge=16, le=1920)] = 640
    height: Annotated[int, Spec("image height", "px", ge=16, le=1080)] = 480
    fx: Annotated[float, Spec("focal length along the image's rows", "px", gt=0)] = 540.0
    fy: Annotated[float, Spec("focal length along its columns", "px", gt=0)] = 540.0
    cx: Annotated[float | None, Spec("principal point's column (null: the middle)", "px", ge=0,
                                     allowed="a pixel column, or null for width / 2")] = None
    cy: Annotated[float | None, Spec("principal point's row (null: the middle)", "px", ge=0,
                                     allowed="a pixel row, or null for height / 2")] = None
    near: Annotated[float, Spec("nearest depth rendered", "m", gt=0)] = 0.1
    far: Annotated[float, Spec("farthest depth rendered", "m", gt="camera.near")] = 2.0
    noise: Annotated[str, Spec("depth noise: none, gaussian (noise_std) or dex (GIGA's)", choices=NOISES)] = "none"
    noise_std: Annotated[float, Spec("gaussian: std of each pixel's depth noise", "m", ge=0)] = 0.001
    gamma_shape: Annotated[float, Spec("dex: shape k of the Gamma(k, 1/k) factor on the image's depth", gt=0)] = 1000.0
    field_std: Annotated[float, Spec("dex: std of the smooth additive field", "m", ge=0)] = 0.005
    field_probability: Annotated[float, Spec("dex: chance an image gets the field", ge=0, le=1)] = 0.5
    field_scale: Annotated[int, Spec("dex: the field is drawn at 1/field_scale of the resolution", ge=1, le=32)] = 4
    workspace: Annotated[float, Spec("edge of the cube on the ground, centred under the object, the cloud is cropped "
                                     "to (VGN's is 0.3)", "m", gt=0)] = 0.3
    voxel_size: Annotated[float, Spec("the fused cloud keeps one point (the mean) per cube of this edge; 0 keeps "
                                      "every pixel's", "m", ge=0)] = 0.002
    calibrate: Annotated[bool, Spec("rescale each noisy image's depth so the table around the object lies at its "
                                    "known height (z = 0), as a robot that knows its table can: dex noise's scale "
                                    "factor otherwise moves the whole cloud about 2 cm along the view")] = True


@CAMERAS.register("depth")
class DepthCamera:
    """`count` pinhole depth views of the object from `distance` m, `polar_deg` off the vertical; their pixels of
    the object back-projected, cropped to the workspace, fused, thinned to `voxel_size` and given normals."""

    Parameters = DepthCameraParameters

    def __init__(self, **parameters: Any) -> None:
        self.p = p = DepthCameraParameters(**parameters)
        self.cx = p.width / 2.0 if p.cx is None else float(p.cx)
        self.cy = p.height / 2.0 if p.cy is None else float(p.cy)
        columns, rows = np.meshgrid(np.arange(p.width, dtype=float), np.arange(p.height, dtype=float) + 1.0)
        # each pixel's ray in the camera's frame at unit depth, sampled where the renderer samples (back_projected)
        self._rays = np.stack([(columns - self.cx) / p.fx, -(rows - self.cy) / p.fy, -np.ones_like(columns)], axis=-1)

    def eyes(self, target: Sequence[float]) -> np.ndarray:
        """(count, 3): where each view is taken from, looking at `target`."""
        p = self.p
        polar = math.radians(p.polar_deg)
        azimuths = np.radians(p.azimuth_deg) + 2.0 * np.pi * np.arange(p.count) / p.count
        offsets = np.column_stack([math.sin(polar) * np.cos(azimuths), math.sin(polar) * np.sin(azimuths),
                                   np.full(p.count, math.cos(polar))])
        return np.asarray(target, float) + p.distance * offsets

    def view_matrix(self, eye: np.ndarray, target: Sequence[float]) -> np.ndarray:
        """The world-to-camera matrix (4 x 4, OpenGL's: the camera looks along its -z, y up in the image). Up is the
        world's vertical, or for a view straight down the direction the camera's azimuth points away from."""
        look = np.asarray(target, float) - eye
        up = (0.0, 0.0, 1.0)
        if np.linalg.norm(np.cross(look / np.linalg.norm(look), up)) < 1e-6:
            azimuth = math.radians(self.p.azimuth_deg)
            up = (-math.cos(azimuth), -math.sin(azimuth), 0.0)
        return np.asarray(pb.computeViewMatrix(eye.tolist(), list(map(float, target)), up)).reshape(4, 4).T

    def projection_matrix(self) -> np.ndarray:
        """The pinhole intrinsics as OpenGL's projection (4 x 4): pixel column u = fx X / -Z + cx, row v (from the
        top) = cy - fy Y / -Z, depth between near and far to [-1, 1]."""
        p = self.p
        near, far = p.near, p.far
        return np.array([
            [2.0 * p.fx / p.width, 0.0, 1.0 - 2.0 * self.cx / p.width, 0.0],
            [0.0, 2.0 * p.fy / p.height, 2.0 * self.cy / p.height - 1.0, 0.0],
            [0.0, 0.0, -(far + near) / (far - near), -2.0 * far * near / (far - near)],
            [0.0, 0.0, -1.0, 0.0]])

    def render(self, client: Any, eye: np.ndarray, target: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """One view: linear depth (h, w; m along the optical axis, `far` where nothing is) and the body id seen at
        each pixel (-1: none)."""
        p = self.p
        view = self.view_matrix(eye, target)
        _, _, _, buffer, body = client.getCameraImage(
            p.width, p.height, view.T.ravel().tolist(), self.projection_matrix().T.ravel().tolist(),
            renderer=pb.ER_TINY_RENDERER)
        buffer = np.asarray(buffer, dtype=float).reshape(p.height, p.width)
        depth = p.far * p.near / (p.far - (p.far - p.near) * buffer)
        return depth, np.asarray(body).reshape(p.height, p.width)

    def pixels(self, points: np.ndarray, eye: np.ndarray, target: Sequence[float]) -> np.ndarray:
        """(n, 2) pixel coordinates (column, row from the top left) of world `points` in the view from `eye`, in the
        images' own pixels (row j is sampled at v = j + 1: `back_projected`)."""
        camera = np.c_[points, np.ones(len(points))] @ self.view_matrix(eye, target).T
        ahead = np.maximum(-camera[:, 2], 1e-9)
        return np.c_[self.p.fx * camera[:, 0] / ahead + self.cx, self.cy - self.p.fy * camera[:, 1] / ahead - 1.0]

    def noisy(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """`depth` with the configured noise drawn from `rng`."""
        p = self.p
        if p.noise == "gaussian":
            return depth + rng.normal(0.0, p.noise_std, size=depth.shape)
        if p.noise == "dex":
            from scipy.ndimage import zoom

            noisy = depth * rng.gamma(p.gamma_shape, 1.0 / p.gamma_shape)
            if rng.uniform() < p.field_probability:
                small = rng.normal(0.0, p.field_std, size=(math.ceil(p.height / p.field_scale),
                                                          math.ceil(p.width / p.field_scale)))
                field = zoom(small, (p.height / small.shape[0], p.width / small.shape[1]), order=3)
                noisy = noisy + field[:p.height, :p.width]
            return noisy
        return depth

    def back_projected(self, depth: np.ndarray, mask: np.ndarray, eye: np.ndarray, target: Sequence[float]) \
            -> np.ndarray:
        """(n, 3) world points of the pixels in `mask`, each at its depth. TinyRenderer samples the pixel in column i
        and row j (from the top) at u = i, v = j + 1 (measured: the clean cloud then lies on the rendered mesh to
        float precision; pixel centres put it a quarter pixel off)."""
        p = self.p
        rows, columns = np.nonzero(mask)
        z = depth[rows, columns]
        camera = np.column_stack([(columns - self.cx) / p.fx * z, -(rows + 1.0 - self.cy) / p.fy * z, -z,
                                  np.ones_like(z)])
        return (camera @ np.linalg.inv(self.view_matrix(eye, target)).T)[:, :3]

    def rays(self, eye: np.ndarray, target: Sequence[float]) -> np.ndarray:
        """(h, w, 3) the world direction of each pixel's ray, scaled to unit depth along the optical axis (pixels
        sampled as the renderer samples them: `back_projected`)."""
        return self._rays @ np.linalg.inv(self.view_matrix(eye, target))[:3, :3].T

    def table_depth(self, eye: np.ndarray, rays: np.ndarray) -> np.ndarray:
        """(h, w) the depth of the table (the ground, z = 0) at each pixel of `rays`; `far` where one misses it."""
        down = rays[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = np.where(down < 0, -eye[2] / down, np.inf)
        return np.minimum(depth, self.p.far)

    def table_scale(self, depth: np.ndarray, table: np.ndarray, bare: np.ndarray, eye: np.ndarray,
                    rays: np.ndarray, target: Sequence[float]) -> float:
        """The factor the image's depth is off by: the median of measured over known depth on the bare table within
        the workspace around `target` (1 where none of it is seen)."""
        hits = eye + rays * table[..., None]
        near = bare & (np.abs(hits[..., :2] - np.asarray(target, float)[:2]) <= self.p.workspace / 2.0).all(axis=-1)
        return float(np.median(depth[near] / table[near])) if near.any() else 1.0

    def observe(self, client: Any, target: Sequence[float], bodies: Sequence[int], rng: np.random.Generator) \
            -> Observation:
        """The views of `bodies` in `client`'s scene, aimed at `target` (m, world), with noise from `rng`."""
        p = self.p
        eyes = self.eyes(target)
        depths, masks, clouds, seen_from = [], [], [], []
        low = np.asarray(target, float) - [p.workspace / 2.0, p.workspace / 2.0, 0.0]
        low[2] = GROUND_CLEARANCE
        high = low + [p.workspace, p.workspace, p.workspace - GROUND_CLEARANCE]
        for eye in eyes:
            clean, body = self.render(client, eye, target)
            rays = self.rays(eye, target)
            table = self.table_depth(eye, rays)
            seen = np.isin(body, list(bodies))
            bare = ~seen & (table < p.far)  # the table in the picture, where nothing stands
            depth = self.noisy(np.where(bare, table, clean), rng)
            if p.calibrate and p.noise != "none":
                depth = depth / self.table_scale(depth, table, bare, eye, rays, target)
            mask = seen & (clean < p.far * (1.0 - 1e-6))
            points = self.back_projected(depth, mask, eye, target)
            points = points[((points >= low) & (points <= high)).all(axis=1)]
            depths.append(np.where(mask, depth, 0.0).astype(np.float32))
            masks.append(mask)
            clouds.append(points)
            seen_from.append(np.broadcast_to(eye, points.shape))
        points, towards = voxel_downsampled(np.concatenate(clouds), p.voxel_size, np.concatenate(seen_from))
        normals = estimated_normals(points, towards) if len(points) else np.zeros((0, 3))
        return Observation(np.stack(depths), np.stack(masks), eyes, points, normals, tuple(map(float, target)))


@CAMERAS.register("none")
def no_camera() -> None:
    """No camera: the planner reads the object's full surface (surfaces/), as before cameras."""
    return None


def observed(camera: Mapping[str, Any], kind: ObjectType, rest: Rest, seed: int, wanted_by: str) -> Observation:
    """The views of `kind` at rest by the camera config `camera`, noise from (seed, the object's name); for
    `wanted_by` (a key and value that need them), a ConfigError if the config has no camera."""
    built = CAMERAS.build(camera)
    if built is None:
        raise ConfigError("camera", camera.get("name", camera["type"]), f"a depth camera (camera=side, top or "
                          f"circle) for {wanted_by}: it reads what the camera sees")
    return observe_alone(built, kind, rest, view_rng(seed, kind.name))


def observe_alone(camera: DepthCamera, kind: ObjectType, rest: Rest, rng: np.random.Generator) -> Observation:
    """The camera's views of object type `kind` alone as it rests, aimed at its centre, in a client of their own: the
    same pixels whichever process renders them. The ground is left out: it lies behind and below the object, so the
    object's pixels and their depths are the same without it (tested), and a view renders 3 to 5 times faster."""
    client = connect()
    try:
        client.setAdditionalSearchPath(pybullet_data.getDataPath())
        instance = ObjectInstance.load(kind, client, rest.pose)
        return camera.observe(client, rest.centre, [instance.body], rng)
    finally:
        client.disconnect()

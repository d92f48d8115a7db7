"""Pictures of the simulated scene: a camera, frames rendered by PyBullet's TinyRenderer (on the CPU, in
DIRECT mode), and the frames of a re-executed trial: snapshots at its phases, or a film from a camera that
follows the hand.

Rendering reads the scene and never steps it, so a filmed trial computes the floats an unfilmed one does.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
import pybullet as pb

from graspexp.core.geometry import rotation_matrices
from graspexp.core.settings import Spec
from graspexp.sim.pose import Pose
from graspexp.sim.simulator import Simulator, result_row
from graspexp.sim.trial import run_trial
from graspexp.sim.world import World

UP = (0.0, 0.0, 1.0)
FOV_DEG = 45.0  # vertical field of view
FRAMING = 1.6  # a framing camera stands this many times the hand-object separation away, at least its distance
SIDE_DEG = 90.0  # trial cameras look across the approach, so the hand does not hide the object
ELEVATION_DEG = 25.0
CLOSE_UP = 5.0  # a trial camera stands at least this many of the object's bounding radii away: it fills half a frame
NEAREST = 0.15  # m: no closer, whatever the object
FAR_AWAY = Pose((0.0, 0.0, 50.0))  # where the hand waits while the object is pictured alone
NEXT_PHASE = {"approach": "close", "close": "lift", "lift": "hold", "hold": "shake"}  # a film's captions


@dataclass(frozen=True)
class RenderSettings:
    """Pictures of trials: their size, and how many grasps of each kind the evaluation's grid shows."""

    enabled: Annotated[bool, Spec("render pictures of trials and grasps (grasps_eval.png, grasps_3d_*.png)")] = True
    width: Annotated[int, Spec("frame width", "px", ge=32, le=1920)] = 320
    height: Annotated[int, Spec("frame height", "px", ge=32, le=1080)] = 240
    grasps: Annotated[int, Spec("grasps_eval.png: the k fresh grasps ranked most likely to succeed, and the k "
                                "most confidently wrong", ge=1, le=10)] = 4


@dataclass(frozen=True)
class Frame:
    """One rendered image: `rgb` (h, w, 3) uint8, `depth` (h, w) the OpenGL depth buffer in [0, 1], `body`
    (h, w) the body id seen at each pixel (-1: none)."""

    rgb: np.ndarray
    depth: np.ndarray
    body: np.ndarray


@dataclass(frozen=True)
class Camera:
    """A pinhole camera at `eye` looking at `target` (m, world frame), z up, `width` x `height` pixels."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    width: int
    height: int
    near: float = 0.01
    far: float = 5.0

    @classmethod
    def around(cls, target: Sequence[float], azimuth_deg: float, elevation_deg: float, distance: float,
               width: int, height: int) -> Camera:
        """A camera `distance` m from `target`, seen from `azimuth_deg` (from +x towards +y) and
        `elevation_deg` above the horizontal."""
        azimuth, elevation = math.radians(azimuth_deg), math.radians(elevation_deg)
        offset = distance * np.array([math.cos(elevation) * math.cos(azimuth),
                                      math.cos(elevation) * math.sin(azimuth), math.sin(elevation)])
        return cls(tuple((np.asarray(target, float) + offset).tolist()), tuple(map(float, target)), width, height)

    @property
    def view(self) -> list[float]:
        return list(pb.computeViewMatrix(self.eye, self.target, UP))

    @property
    def projection(self) -> list[float]:
        return list(pb.computeProjectionMatrixFOV(FOV_DEG, self.width / self.height, self.near, self.far))

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (n, 3) -> pixel coordinates (n, 2: column, row from the top left) and their depth in the
        depth buffer's scale, with the same matrices the renderer uses (OpenGL's, column-major)."""
        view = np.asarray(self.view).reshape(4, 4).T
        projection = np.asarray(self.projection).reshape(4, 4).T
        clip = (projection @ view @ np.c_[points, np.ones(len(points))].T).T
        ndc = clip[:, :3] / clip[:, 3:4]
        pixels = np.c_[(ndc[:, 0] + 1.0) / 2.0 * self.width, (1.0 - ndc[:, 1]) / 2.0 * self.height]
        return pixels, (ndc[:, 2] + 1.0) / 2.0


def render(client: Any, camera: Camera) -> Frame:
    """What `camera` sees of the client's scene now (TinyRenderer: no display, no GPU needed)."""
    width, height, rgba, depth, body = client.getCameraImage(camera.width, camera.height, camera.view,
                                                             camera.projection, renderer=pb.ER_TINY_RENDERER)
    return Frame(np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3],
                 np.asarray(depth, dtype=float).reshape(height, width), np.asarray(body).reshape(height, width))


def framing_camera(tcp: Sequence[float], object_position: Sequence[float], azimuth_deg: float,
                   width: int, height: int, radius: float) -> Camera:
    """A camera on the object and the hand both: aimed between them, near enough that the object (of bounding
    `radius`, m) fills about half the frame, and far enough to see both when they are apart (a drop)."""
    tcp, obj = np.asarray(tcp, float), np.asarray(object_position, float)
    distance = max(NEAREST, CLOSE_UP * radius, FRAMING * float(np.linalg.norm(tcp - obj)))
    return Camera.around((tcp + obj) / 2.0, azimuth_deg, ELEVATION_DEG, distance, width, height)


def side_azimuth(direction: Sequence[float]) -> float:
    """The azimuth (deg) that looks across an approach `direction` (gripper towards object)."""
    return math.degrees(math.atan2(-direction[1], -direction[0])) + SIDE_DEG


@dataclass(frozen=True)
class Replayed:
    """A re-executed grasp: its dataset row as the trial measured it again, and its frames with a caption each."""

    row: dict[str, Any]
    frames: list[Frame]
    captions: list[str]


class _FilmedWorld:
    """The world as a trial sees it, with `on_step(steps)` called after every step it takes (rendering only
    reads the scene, so the trial's floats stay as they are)."""

    def __init__(self, world: World, on_step: Callable[[int], None]) -> None:
        self._world, self._on_step, self._steps = world, on_step, 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self._world, name)

    def step(self) -> None:
        self._world.step()
        self._steps += 1
        self._on_step(self._steps)


def replay_grasp(simulator: Simulator, stream: int, grasp_id: int, width: int, height: int,
                 every: int | None = None) -> Replayed:
    """Execute grasp `grasp_id` of `stream` again, pictured by a camera on the hand and the object: one frame
    when the fingers have closed and one when the trial ends (the end of the hold, or the moment it failed);
    with `every`, a film instead: a frame every `every` simulation steps and at the end of each phase."""
    world = simulator.world
    candidate = simulator.candidate(stream, grasp_id)
    azimuth = side_azimuth(candidate.direction)
    frames, captions = [], []
    phase = ["approach"]
    radius = world.rest.radius

    def shoot(caption: str) -> None:
        tcp = world.gripper.tcp_pose().position
        obj = world.object.frame().position
        frames.append(render(world.client, framing_camera(tcp, obj, azimuth, width, height, radius)))
        captions.append(caption)

    def film(steps: int) -> None:
        if steps % every == 0:
            shoot(f"{phase[0]}  t={steps * world.physics.time_step:.2f} s")

    def observe(ended: str) -> None:
        if every is None and ended == "close":
            shoot("fingers closed")
        elif every is not None:
            shoot(f"{ended} done")
            phase[0] = NEXT_PHASE.get(ended, ended)

    filmed = world if every is None else _FilmedWorld(world, film)
    result = run_trial(filmed, candidate, simulator.spec.protocol, observe=observe)
    shoot(f"end: {result.outcome.value}")
    return Replayed({"grasp_id": grasp_id, **result_row(result)}, frames, captions)


@dataclass(frozen=True)
class GraspMarks:
    """Grasps pictured around their object at rest (its mesh as rendered, in grey; the background painted out):
    per grasp a spine from its TCP (where closing began) out along its approach, back to where the hand came
    from. Pixel coordinates (n, 2) of the TCP and the spine's outer end; `hidden`: that end is behind the object
    in this view."""

    image: np.ndarray
    tcp: np.ndarray
    outer: np.ndarray
    hidden: np.ndarray


VIEWS = ((45.0, 35.0), (225.0, 35.0))  # (azimuth, elevation) in degrees: two opposite sides of the object
SPINE = 0.04  # m: how far a spine reaches out past the object's bounding sphere
OCCLUSION_SLACK = 1e-4  # depth-buffer units
BACKDROP = (245, 245, 245)  # RGB behind the object


def mark_grasps(simulator: Simulator, positions: np.ndarray, quaternions: np.ndarray, width: int,
                height: int) -> list[GraspMarks]:
    """The object alone at rest, from each of VIEWS, with the grasps (TCP `positions` (n, 3) and orientations
    `quaternions` (n, 4, x y z w) in the object frame, as the dataset records them) projected onto it. The view
    holds the object's bounding sphere and the spines' reach past it; a TCP that stopped far off lies outside."""
    world = simulator.world
    world.reset(FAR_AWAY)
    rest = world.rest_pose
    turn = rotation_matrices(np.asarray([rest.orientation]))[0]
    tcp = np.asarray(positions, float).reshape(-1, 3) @ turn.T + np.asarray(rest.position)
    approach = rotation_matrices(np.asarray(quaternions, float).reshape(-1, 4))[:, :, 2] @ turn.T  # TCP z, world
    low, high = (np.asarray(corner) for corner in world.client.getAABB(world.object.body))
    radius = float(np.linalg.norm(high - low)) / 2.0
    centre = np.asarray(world.object_centre)
    reach = radius + SPINE - np.einsum("ij,ij->i", tcp - centre, -approach)  # out past the bounding sphere
    outer = tcp - np.maximum(reach, SPINE)[:, None] * approach
    distance = 1.1 * (radius + SPINE) / math.sin(math.radians(FOV_DEG / 2))  # grasps far off leave the frame
    marks = []
    for azimuth, elevation in VIEWS:
        camera = Camera.around(centre, azimuth, elevation, distance, width, height)
        frame = render(world.client, camera)
        tcp_px, _ = camera.project(tcp)
        outer_px, depth = camera.project(outer)
        column = np.clip(outer_px[:, 0].astype(int), 0, width - 1)
        row = np.clip(outer_px[:, 1].astype(int), 0, height - 1)
        grey = frame.rgb.mean(axis=2, keepdims=True) * 0.7 + 50.0  # shaded: red and green spines read on any object
        image = np.where(frame.body[:, :, None] == world.object.body, grey, BACKDROP).astype(np.uint8)
        marks.append(GraspMarks(image, tcp_px, outer_px, depth > frame.depth[row, column] + OCCLUSION_SLACK))
    return marks

"""Grasp candidate samplers: where the gripper comes from and how it is turned.

`hemisphere` aims every candidate at the object's centre and knows nothing of its surface. `antipodal` (Dex-Net,
GPD, the BURG toolkit) and `surface_normal` (VGN) sample the object's surface mesh where the trial finds it, at
rest in the world, and take the hand's geometry: the runtime inputs `surface` and `hand` (build_sampler gives a
sampler those it declares). Every draw comes from the grasp's own random stream, so a candidate depends on
(seed, stream, grasp id) alone, in any worker.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Annotated, Any

import numpy as np
import pybullet as pb
import trimesh

from graspexp.core.errors import ConfigError
from graspexp.core.geometry import matrix_to_quaternion, quaternion_facing, quaternion_product, rotation_matrices
from graspexp.core.settings import Spec, declared_fields
from graspexp.sim.camera import Observation
from graspexp.sim.grippers.hand import HandGeometry
from graspexp.sim.meshes import ConvexHulls, area_points
from graspexp.sim.objects.object_type import ObjectType
from graspexp.sim.pose import Pose
from graspexp.sim.registries import SAMPLERS


@dataclass(frozen=True)
class GraspCandidate:
    """An approach `direction` (unit vector, gripper towards object), the TCP `orientation`
    (quaternion x, y, z, w), the start `distance` (m) of the TCP from the aim point, the `offset` (m, world axes)
    of the aim point from the object centre (a surface sampler's grasp point; a perturbed grasp's nudge), and the
    `depth` (m) past the aim point where the approach stops (None: the protocol's or the object's approach depth,
    measured from the centre)."""

    direction: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    distance: float
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    depth: float | None = None


def perturb(candidate: GraspCandidate, rng: np.random.Generator, position_std: float, rotation_std: float) -> GraspCandidate:
    """The same grasp nudged: Gaussian offset (std in m per axis) and a rotation about a uniformly random
    axis by a Gaussian angle (std in rad). Used for robustness scores and for the label audit."""
    offset = rng.normal(0.0, position_std, size=3)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.normal(0.0, rotation_std)
    turn = np.append(axis * math.sin(angle / 2.0), math.cos(angle / 2.0))
    orientation = quaternion_product(turn, candidate.orientation)  # exact for a zero nudge: no nudge at all
    return replace(candidate, orientation=tuple(orientation.tolist()),
                   offset=tuple((np.asarray(candidate.offset) + offset).tolist()))


Distance = Annotated[float, Spec("TCP start distance from the aim point (the standoff)", "m", gt=0)]
PolarMax = Annotated[float, Spec("largest angle of an approach from straight down (90: from the side, never from "
                                 "under the ground)", "deg", ge=0, le=180)]


@dataclass(frozen=True, kw_only=True)
class HemisphereParameters:
    polar_min_deg: Annotated[float, Spec("smallest polar angle, 0 = straight down", "deg", ge=0,
                                         le="sampler.polar_max_deg")] = 0.0
    polar_max_deg: Annotated[float, Spec("largest polar angle (steeper side approaches put the lower finger into "
                                         "the ground)", "deg", ge=0, le=90)] = 60.0
    distance: Distance = 0.15
    orientation_noise: Annotated[float, Spec("Gaussian std on roll, pitch and yaw (the report's value)", "rad",
                                             ge=0)] = 0.1


@SAMPLERS.register("hemisphere")
class HemisphereSampler:
    """Approach directions uniform over a spherical cap above the object, polar angle measured from
    straight down; the TCP faces the centre, turned by a uniform roll about the approach axis, then
    perturbed by Gaussian noise on roll, pitch and yaw (rad)."""

    Parameters = HemisphereParameters

    def __init__(self, **parameters: Any) -> None:
        p = HemisphereParameters(**parameters)
        self.cos_range = (math.cos(math.radians(p.polar_max_deg)), math.cos(math.radians(p.polar_min_deg)))
        self.distance = float(p.distance)
        self.orientation_noise = float(p.orientation_noise)

    def sample(self, rng: np.random.Generator) -> GraspCandidate:
        cos_polar = rng.uniform(*self.cos_range)
        azimuth = rng.uniform(-math.pi, math.pi)
        sin_polar = math.sqrt(max(0.0, 1.0 - cos_polar**2))
        outward = np.array([sin_polar * math.cos(azimuth), sin_polar * math.sin(azimuth), cos_polar])
        facing = quaternion_facing(-outward, roll=rng.uniform(-math.pi, math.pi))
        noise = pb.getQuaternionFromEuler(rng.normal(0.0, self.orientation_noise, size=3).tolist())
        orientation = pb.multiplyTransforms((0, 0, 0), facing, (0, 0, 0), noise)[1]
        return GraspCandidate(tuple((-outward).tolist()), tuple(orientation), self.distance)


ORIGIN = Pose((0.0, 0.0, 0.0))


@dataclass(frozen=True, eq=False)
class RestingSurface:
    """The object where a trial finds it (m, world frame: the ground is z = 0, the object at rest, its frame at
    `transform`): its surface `mesh`, its collision `hulls` (made when a sampler first reads them), and the
    `centre` candidates' offsets are measured from (the world's object centre)."""

    mesh: trimesh.Trimesh
    centre: tuple[float, float, float]
    obj: ObjectType
    transform: np.ndarray

    @cached_property
    def hulls(self) -> ConvexHulls:
        """The convex hulls the physics collides, at rest: the surface the fingers touch."""
        return self.obj.collision_hulls().transformed(self.transform)

    @classmethod
    def of(cls, obj: ObjectType, sampler: str, rest: Pose = ORIGIN,
           centre: tuple[float, float, float] | None = None) -> RestingSurface:
        """`obj`'s surface with its frame at `rest`, aimed at `centre` (None: its bounding box's centre); an
        object without a surface mesh is a config mistake for a `sampler` that needs one."""
        mesh = obj.surface_mesh()
        if len(mesh.faces) == 0:
            raise ConfigError("sampler.type", sampler, f"a sampler that needs no surface mesh (hemisphere) for "
                              f"object {obj.name!r}", f"{obj.source} has no visual geometry to sample")
        transform = np.eye(4)
        transform[:3, :3] = rotation_matrices(np.array([rest.orientation]))[0]
        transform[:3, 3] = rest.position
        mesh.apply_transform(transform)
        return cls(mesh, tuple(mesh.bounds.mean(axis=0).tolist()) if centre is None else tuple(centre), obj,
                   transform)


def build_sampler(cfg: Mapping[str, Any], hand: HandGeometry, surface: Callable[[], RestingSurface],
                  view: Callable[[], Observation]) -> Any:
    """The sampler `cfg` names, given the runtime inputs it declares: the hand's geometry, the object's surface
    at rest and the camera's view of it (each made only for a sampler that takes it: hemisphere never loads a
    mesh, the mesh samplers never render)."""
    declared = declared_fields(SAMPLERS.check(cfg))
    inputs: dict[str, Any] = {}
    if "hand" in declared:
        inputs["hand"] = hand
    if "surface" in declared:
        inputs["surface"] = surface()
    if "view" in declared:
        inputs["view"] = view()
    return SAMPLERS.build(cfg, **inputs)


MAX_DRAWS = 1000  # draws of `tries` pairs before a surface sampler gives up: no candidate exists


class NoCandidate(Exception):
    """A sampler gave up on one grasp's draw: no candidate it could find on this object. A fault of that grasp (its
    row is recorded `failed`, saying so), not of the config: the same sampler may find candidates for the others.
    Where a config is judged on one draw (a preparation check), `config_error` is what it says."""

    def __init__(self, key: str, value: Any, allowed: str, hint: str) -> None:
        self.key, self.value, self.allowed, self.hint = key, value, allowed, hint
        super().__init__(f"no candidate: {key}={value!r} found none ({allowed}; {hint})")

    def __reduce__(self) -> tuple[Any, ...]:  # raised in a worker process, read in the driver's
        return type(self), (self.key, self.value, self.allowed, self.hint)

    def config_error(self) -> ConfigError:
        return ConfigError(self.key, self.value, self.allowed, self.hint)


class _Faces:
    """A mesh's triangles (f, 3, 3), outward normals and area shares, read once: trimesh checks its caches on
    every property access."""

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        self.triangles = np.asarray(mesh.triangles)
        self.normals = np.asarray(mesh.face_normals)
        self.shares = np.asarray(mesh.area_faces) / mesh.area

    def points(self, rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
        """`count` points uniform over the surface (by area) and the outward normals of their triangles."""
        points, faces = area_points(self.triangles, self.shares, rng, count)
        return points, self.normals[faces]


def _perpendiculars(axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per unit axis (n, 3): the unit vector perpendicular to it that points most steeply down (any perpendicular
    for a vertical axis), and the axis crossed with it; together they span the plane about the axis."""
    down = np.array([0.0, 0.0, -1.0]) + axes[:, 2:3] * axes  # -z minus its component along the axis
    vertical = np.linalg.norm(down, axis=1) < 1e-9
    down[vertical] = np.cross(axes[vertical], [1.0, 0.0, 0.0])
    down /= np.linalg.norm(down, axis=1, keepdims=True)
    return down, np.cross(axes, down)


def _in_cone(axes: np.ndarray, half_angle: float, rng: np.random.Generator) -> np.ndarray:
    """Unit directions uniform over the cone of `half_angle` (rad) about each unit axis (n, 3)."""
    cos_angle = rng.uniform(math.cos(half_angle), 1.0, size=(len(axes), 1))
    turn = rng.uniform(-math.pi, math.pi, size=(len(axes), 1))
    side, other = _perpendiculars(axes)
    sin_angle = np.sqrt(1.0 - cos_angle**2)
    return cos_angle * axes + sin_angle * (np.cos(turn) * side + np.sin(turn) * other)


def facing_with_axis(direction: np.ndarray, axis: np.ndarray, closing_axis: tuple[float, float, float]) \
        -> tuple[float, float, float, float]:
    """The TCP orientation whose z points along `direction` and whose `closing_axis` (TCP frame, perpendicular to
    its z) lies along `axis` (world; perpendicular to `direction`)."""
    closing = np.asarray(closing_axis)
    tcp_frame = np.column_stack([closing, np.array([0.0, 0.0, 1.0]), np.cross(closing, [0.0, 0.0, 1.0])])
    world_frame = np.column_stack([axis, direction, np.cross(axis, direction)])
    return matrix_to_quaternion(world_frame @ tcp_frame.T)


def _checked_hand(hand: HandGeometry, sampler: str) -> tuple[float, float, float] | None:
    """The closing axis of a hand an antipodal sampler can use (None: no single axis): it must open, and close
    across its approach."""
    if not hand.max_opening or hand.max_opening <= 0.0:
        raise ConfigError("gripper.max_opening", hand.max_opening, f"a positive opening (m) for sampler={sampler}",
                          "state the distance between the open pads in the gripper's YAML")
    if hand.closing_axis is not None and abs(hand.closing_axis[2]) > 1e-6:
        raise ConfigError("gripper.closing_axis", list(hand.closing_axis), f"an axis across the approach (z = 0 in "
                          f"the TCP frame) for sampler={sampler}")
    return hand.closing_axis


@dataclass(frozen=True, kw_only=True)
class AntipodalParameters:
    friction_coefficient: Annotated[float, Spec("mu of the friction cone: half-angle atan(mu), 26.6 degrees at 0.5",
                                                gt=0, le=2)] = 0.5
    axis_tilt_max_deg: Annotated[float, Spec("largest angle of the contact axis from horizontal (90: any): steeper "
                                             "pinches put a finger under the object", "deg", ge=0, le=90)] = 30.0
    approach_min_deg: Annotated[float, Spec("smallest approach angle about the contact axis, 0 = the steepest "
                                            "downward one", "deg", ge=-180, le="sampler.approach_max_deg")] = -60.0
    approach_max_deg: Annotated[float, Spec("largest approach angle about the contact axis", "deg", ge=-180,
                                            le=180)] = 60.0
    polar_max_deg: PolarMax = 90.0
    distance: Distance = 0.15
    min_contact_height: Annotated[float, Spec("lowest contact height above the ground a finger can reach", "m",
                                              ge=0)] = 0.005
    tries: Annotated[int, Spec("pairs tried per draw (a sixth kept on the duck, half on the mug); a draw that keeps "
                               "none draws again", ge=1)] = 8


@SAMPLERS.register("antipodal")
class AntipodalSampler:
    """Antipodal pairs on the collision hulls, the surface the fingers meet (the visual mesh can stand centimetres
    off them, and a hollow visual cup is solid in the physics): a point uniform by area on the hulls' outer
    surface, a ray from it into the object inside the friction cone (half-angle atan(mu) about the inward normal)
    to where it leaves the union of the hulls, kept when the normal there also lies in the cone about the ray,
    the contact axis is within `axis_tilt_max_deg` of horizontal (a steeper pinch puts one finger under the
    object), the pair fits the open hand (narrower than max_opening) and both contacts are at least
    `min_contact_height` above the ground. The hand closes along the contact axis with its TCP at the contacts'
    midpoint, approaching at an angle about that axis measured from the steepest downward approach (0 = as
    steep as the axis allows), never from more than `polar_max_deg` off straight down; a hand without a closing
    axis (three fingers) takes a uniform roll about the approach. `tries` pairs are drawn at once; a draw that
    keeps none draws again from the same stream."""

    Parameters = AntipodalParameters

    def __init__(self, surface: RestingSurface, hand: HandGeometry, **parameters: Any) -> None:
        self._rules(AntipodalParameters(**parameters), hand, "antipodal", surface.centre)
        self.surface, self.hulls = surface, surface.hulls

    def _rules(self, p: AntipodalParameters, hand: HandGeometry, sampler: str,
               centre: tuple[float, float, float]) -> None:
        """What every antipodal sampler keeps and how it turns a pair into a candidate; offsets from `centre`."""
        self.closing_axis = _checked_hand(hand, sampler)
        self.centre = np.asarray(centre, float)
        self.friction_coefficient = float(p.friction_coefficient)
        self.half_angle = math.atan(p.friction_coefficient)
        self.cos_cone = math.cos(self.half_angle)
        self.max_rise = math.sin(math.radians(p.axis_tilt_max_deg))  # an axis's |z| at most this
        self.approach_range = (math.radians(p.approach_min_deg), math.radians(p.approach_max_deg))
        self.min_down = math.cos(math.radians(p.polar_max_deg))  # an approach's -z component at least this
        self.distance = float(p.distance)
        self.min_height = float(p.min_contact_height)
        self.tries = int(p.tries)
        self.max_opening = hand.max_opening

    def pairs(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One draw of `tries` pairs: first contacts, second contacts (the first again where the ray entered
        nothing), the contact axes (unit, first to second: the rays) and whether each pair is kept."""
        points, normals, outer = self.hulls.draw(rng, self.tries)
        rays = _in_cone(-normals, self.half_angle, rng)
        width, exit_normals = self.hulls.exits(points, rays)
        exits = points + width[:, None] * rays
        leaving = np.einsum("ij,ij->i", exit_normals, rays) >= self.cos_cone
        level = np.abs(rays[:, 2]) <= self.max_rise + 1e-12
        kept = outer & leaving & level & (width > 0.0) & (width < self.max_opening) & \
            (np.minimum(points[:, 2], exits[:, 2]) >= self.min_height)
        return points, exits, rays, kept

    def sample(self, rng: np.random.Generator) -> GraspCandidate:
        for _ in range(MAX_DRAWS):
            first, second, axes, kept = self.pairs(rng)
            down, side = _perpendiculars(axes)
            angles = rng.uniform(*self.approach_range, size=(self.tries, 1))
            rolls = rng.uniform(-math.pi, math.pi, size=self.tries)
            directions = np.cos(angles) * down + np.sin(angles) * side
            kept &= -directions[:, 2] >= self.min_down - 1e-12
            if kept.any():
                k = int(np.argmax(kept))
                orientation = quaternion_facing(directions[k], rolls[k]) if self.closing_axis is None else \
                    facing_with_axis(directions[k], axes[k], self.closing_axis)
                midpoint = (first[k] + second[k]) / 2.0
                return GraspCandidate(tuple(directions[k].tolist()), orientation, self.distance,
                                      tuple((midpoint - self.centre).tolist()), 0.0)
        raise NoCandidate("sampler.friction_coefficient", self.friction_coefficient, "a sampler that finds an "
                          f"antipodal pair on this object ({MAX_DRAWS * self.tries} tried)",
                          "raise it, or use a gripper that opens wider")


@dataclass(frozen=True, kw_only=True)
class SurfaceNormalParameters:
    depth_min: Annotated[float, Spec("smallest depth of the TCP past the surface point (negative: short of it)", "m",
                                     le="sampler.depth_max")] = 0.0
    depth_max: Annotated[float, Spec("largest depth of the TCP past the surface point", "m")] = 0.03
    polar_max_deg: PolarMax = 90.0
    distance: Distance = 0.15
    tries: Annotated[int, Spec("surface points drawn at once", ge=1)] = 16


@SAMPLERS.register("surface_normal")
class SurfaceNormalSampler:
    """VGN-style approaches: a surface point uniform by area, approached along its inward normal with a uniform
    roll, the TCP stopping `depth_min` to `depth_max` past the point; points whose approach would come from more
    than `polar_max_deg` off straight down are drawn again."""

    Parameters = SurfaceNormalParameters

    def __init__(self, surface: RestingSurface, **parameters: Any) -> None:
        self._rules(SurfaceNormalParameters(**parameters), surface.centre)
        self.faces = _Faces(surface.mesh)

    def _rules(self, p: SurfaceNormalParameters, centre: tuple[float, float, float]) -> None:
        self.depths = (float(p.depth_min), float(p.depth_max))
        self.min_down = math.cos(math.radians(p.polar_max_deg))
        self.distance = float(p.distance)
        self.tries = int(p.tries)
        self.centre = np.asarray(centre, float)

    def points(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """`tries` surface points uniform by area and their outward normals."""
        return self.faces.points(rng, self.tries)

    def sample(self, rng: np.random.Generator) -> GraspCandidate:
        for _ in range(MAX_DRAWS):
            points, normals = self.points(rng)
            rolls = rng.uniform(-math.pi, math.pi, size=self.tries)
            depths = rng.uniform(*self.depths, size=self.tries)
            kept = normals[:, 2] >= self.min_down - 1e-12  # the approach -normal points down at least this much
            if kept.any():
                k = int(np.argmax(kept))
                direction = -normals[k]
                return GraspCandidate(tuple(direction.tolist()), quaternion_facing(direction, rolls[k]), self.distance,
                                      tuple((points[k] - self.centre).tolist()), float(depths[k]))
        raise NoCandidate("sampler.polar_max_deg", math.degrees(math.acos(self.min_down)),
                          "an angle some of the object's surface faces", "raise it")


@dataclass(frozen=True, kw_only=True)
class ViewAntipodalParameters(AntipodalParameters):
    contact_radius: Annotated[float, Spec("how near a ray a cloud point must lie to be its second contact (about "
                                          "the camera's voxel size)", "m", gt=0)] = 0.003
    far_side: Annotated[str, Spec("seen: the second contact is a cloud point facing along the ray; extent: where the "
                                  "camera saw none, the farthest cloud point along the ray within column_radius of "
                                  "it (the object is at least as deep as what was seen)",
                                  choices=("seen", "extent"))] = "extent"
    column_radius: Annotated[float, Spec("far_side=extent: the cloud points this near the ray measure the object's "
                                         "depth along it", "m", gt=0)] = 0.01


@SAMPLERS.register("view_antipodal")
class ViewAntipodalSampler(AntipodalSampler):
    """The antipodal rule on what the camera saw (GPD samples so): a point of the view's cloud, a ray from it into
    the object inside the friction cone about its inward normal, and as second contact the nearest cloud point
    within `contact_radius` of the ray whose normal lies in the cone about it; the pair is kept and turned into a
    candidate as `antipodal` keeps and turns its pairs. One view rarely sees both sides of an object: where it saw
    no such point (`far_side=extent`), the second contact is the farthest cloud point along the ray within
    `column_radius` of it, so the hand closes across as much of the object as the camera saw. Only points the
    camera saw pick a grasp."""

    Parameters = ViewAntipodalParameters

    def __init__(self, view: Observation, hand: HandGeometry, **parameters: Any) -> None:
        p = ViewAntipodalParameters(**parameters)
        self._rules(p, hand, "view_antipodal", view.target)
        self.radius = float(p.contact_radius)
        self.column = float(p.column_radius) if p.far_side == "extent" else None
        self.cloud, self.normals = _checked_cloud(view, "view_antipodal")

    def pairs(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        picked = rng.integers(0, len(self.cloud), size=self.tries)
        points, normals = self.cloud[picked], self.normals[picked]
        rays = _in_cone(-normals, self.half_angle, rng)
        relative = self.cloud[None] - points[:, None]  # (tries, n, 3)
        along = np.einsum("tnj,tj->tn", relative, rays)
        off = np.linalg.norm(relative - along[..., None] * rays[:, None], axis=2)
        facing = np.einsum("nj,tj->tn", self.normals, rays) >= self.cos_cone
        ahead = (along > 2.0 * self.radius) & (along < self.max_opening)
        width = np.where((off <= self.radius) & ahead & facing, along, np.inf).min(axis=1)
        if self.column is not None:  # the far side unseen: as deep as the cloud reaches along the ray
            extent = np.where((off <= self.column) & ahead, along, -np.inf).max(axis=1)
            width = np.where(np.isfinite(width), width, extent)
        found = np.isfinite(width)
        width = np.where(found, width, 0.0)
        exits = points + width[:, None] * rays
        level = np.abs(rays[:, 2]) <= self.max_rise + 1e-12
        kept = found & level & (np.minimum(points[:, 2], exits[:, 2]) >= self.min_height)
        return points, exits, rays, kept


@SAMPLERS.register("view_normal")
class ViewNormalSampler(SurfaceNormalSampler):
    """VGN-style approaches on what the camera saw: a point of the view's cloud (the cloud is thinned to a voxel
    grid, so about uniform by visible area), approached along its inward normal as `surface_normal` approaches."""

    Parameters = SurfaceNormalParameters

    def __init__(self, view: Observation, **parameters: Any) -> None:
        self._rules(SurfaceNormalParameters(**parameters), view.target)
        self.cloud, self.normals = _checked_cloud(view, "view_normal")

    def points(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        picked = rng.integers(0, len(self.cloud), size=self.tries)
        return self.cloud[picked], self.normals[picked]


def _checked_cloud(view: Observation, sampler: str) -> tuple[np.ndarray, np.ndarray]:
    """The view's points and normals, if the camera saw the object at all."""
    if len(view.points) == 0:
        raise NoCandidate("camera", "its views", f"views that see the object for sampler={sampler}",
                          "no point of it is in the cropped views: aim the camera at it, or widen camera.workspace")
    return view.points, view.normals

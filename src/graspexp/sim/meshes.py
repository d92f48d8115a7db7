"""Mesh import: read a mesh file, check that it bounds a solid, split it into convex parts for collision, and
compute its mass properties; the surface of a URDF's visual geometry, and the convex hulls of its collision geometry
(what the physics touches: points on their outer surface, rays that leave their union).

PyBullet makes one convex hull of each `o` (or `g`) group of an OBJ collision mesh, so a decomposition is
written as one group per convex part. Decompositions take seconds to minutes, so they are cached under the
mesh's content hash and the method's options: a sweep over scales, masses or grippers decomposes once.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb
import trimesh

from graspexp.core.errors import ConfigError
from graspexp.sim.assets import cache_path, content_hash, find_mesh

MESH_SUFFIXES = (".obj", ".stl", ".ply")
DECOMPOSITIONS = ("coacd", "vhacd", "hull")  # hull: the mesh as one convex hull, as PyBullet takes any mesh
# Each method's options where a run gives none: CoACD with concavity threshold 0.1 (coarser than its own 0.05: fewer
# hulls, decomposed sooner; docs/results.md compares it with V-HACD and a fine 0.03); V-HACD with its own defaults.
DEFAULT_OPTIONS: dict[str, dict[str, Any]] = {"coacd": {"threshold": 0.1}, "vhacd": {}, "hull": {}}


def read_mesh(path: Path, key: str, value: Any) -> trimesh.Trimesh:
    """The mesh in `path` as one welded triangle mesh (vertices split only by texture seams merged), checked to
    bound a solid: closed (watertight), consistently wound, with a positive volume."""
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ConfigError(key, value, f"a mesh file ({', '.join(MESH_SUFFIXES)})")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as error:  # trimesh raises whatever its parsers do on a damaged file
        raise ConfigError(key, value, "a readable mesh file", f"{path}: {error}") from error
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ConfigError(key, value, "a mesh file with triangles", f"{path} holds none")
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    if not mesh.is_watertight:
        raise ConfigError(key, value, "a watertight mesh (its inertia and decomposition need a closed surface)",
                          f"{path} has open edges")
    if not mesh.is_volume or mesh.volume <= 0.0:
        raise ConfigError(key, value, "a mesh that encloses a volume", f"{path}: volume {mesh.volume:.3g}")
    return mesh


@dataclass(frozen=True)
class MassProperties:
    """A uniform solid's centre of mass (m) and principal moments (kg m^2) about it, along the principal axes
    whose orientation in the mesh frame is `axes` (quaternion x, y, z, w)."""

    centre: tuple[float, float, float]
    moments: tuple[float, float, float]
    axes: tuple[float, float, float, float]


def mass_properties(mesh: trimesh.Trimesh, mass: float) -> MassProperties:
    """The mass properties of `mesh` (in m) at the uniform density that gives it `mass` (kg)."""
    solid = mesh.copy()
    solid.density = mass / solid.volume
    moments, vectors = trimesh.inertia.principal_axis(solid.moment_inertia)
    rotation = np.asarray(vectors).T  # columns: the principal axes in the mesh frame
    if np.linalg.det(rotation) < 0:
        rotation[:, 2] *= -1.0
    return MassProperties(tuple(map(float, solid.center_mass)), tuple(map(float, moments)),
                          _quaternion(rotation))


def _quaternion(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """x, y, z, w of a proper rotation matrix."""
    w, x, y, z = trimesh.transformations.quaternion_from_matrix(np.vstack([np.hstack([rotation, np.zeros((3, 1))]),
                                                                           [0.0, 0.0, 0.0, 1.0]]))
    return float(x), float(y), float(z), float(w)


def decompose(mesh: trimesh.Trimesh, source: bytes, stem: str, method: str, options: Mapping[str, Any] | None,
              cache_dir: Path) -> tuple[Path, bool]:
    """The collision OBJ of `mesh` (whose file `stem` holds `source`), one `o` group per convex part, from the
    cache when an earlier run made it with the same method and options (None: the method's `DEFAULT_OPTIONS`);
    and whether this call made it."""
    options = DEFAULT_OPTIONS.get(method, {}) if options is None else options
    name = f"{stem}.{method}.{content_hash(source, method, json.dumps(dict(options), sort_keys=True))}.obj"
    made = not (cache_dir / name).is_file()
    path = cache_path(cache_dir, name, lambda tmp: write_parts(tmp, convex_parts(mesh, method, options)))
    return path, made


def convex_parts(mesh: trimesh.Trimesh, method: str, options: Mapping[str, Any]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Convex parts (vertices, faces) of `mesh` by `method`, called with `options` as keyword arguments."""
    key = "object.decomposition_options"
    try:
        if method == "coacd":
            try:
                import coacd
            except ImportError as error:
                raise ConfigError("object.decomposition", method, "an installed decomposition",
                                  "pip install coacd (or graspexp[mesh]), or object.decomposition=vhacd") from error
            coacd.set_log_level("error")
            parts = coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), **{"seed": 0, **options})
            return [(np.asarray(v), np.asarray(f)) for v, f in parts]
        if method == "vhacd":
            return _vhacd(mesh, options)
        hull = mesh.convex_hull
        return [(hull.vertices, hull.faces)]
    except TypeError as error:  # an option the method does not take
        raise ConfigError(key, dict(options), f"keyword arguments {method} takes", str(error)) from error


def _vhacd(mesh: trimesh.Trimesh, options: Mapping[str, Any]) -> list[tuple[np.ndarray, np.ndarray]]:
    """PyBullet's V-HACD, which reads and writes files and prints its progress to standard output."""
    with tempfile.TemporaryDirectory() as folder:
        source, target, log = (Path(folder) / name for name in ("in.obj", "out.obj", "log.txt"))
        mesh.export(source)
        with _quiet():
            pb.vhacd(str(source), str(target), str(log), **options)
        return obj_groups(target)


@contextmanager
def _quiet() -> Iterator[None]:
    """Standard output silenced at the file-descriptor level (C++ code writes to it directly)."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as sink:
        os.dup2(sink.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def write_parts(path: Path, parts: list[tuple[np.ndarray, np.ndarray]]) -> None:
    """An OBJ with one `o hull_k` group per part (global 1-based vertex indices)."""
    lines, base = [], 1
    for k, (vertices, faces) in enumerate(parts):
        lines.append(f"o hull_{k}")
        lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in np.asarray(vertices, dtype=float)]
        lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in np.asarray(faces, dtype=int)]
        base += len(vertices)
    path.write_text("\n".join(lines) + "\n")


def obj_groups(path: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """The `o`/`g` groups of an OBJ as (vertices, faces) with the vertices each group's faces use."""
    vertices, groups = [], []
    for line in path.read_text().splitlines():
        tokens = line.split()
        if not tokens:
            continue
        if tokens[0] in ("o", "g"):
            groups.append([])
        elif tokens[0] == "v":
            vertices.append([float(t) for t in tokens[1:4]])
        elif tokens[0] == "f":
            if not groups:
                groups.append([])
            groups[-1].append([int(t.split("/")[0]) - 1 for t in tokens[1:4]])
    points = np.asarray(vertices)
    parts = []
    for faces in filter(None, groups):
        used, local = np.unique(np.asarray(faces), return_inverse=True)
        parts.append((points[used], local.reshape(-1, 3)))
    return parts


def count_parts(path: Path) -> int:
    """How many convex hulls PyBullet makes of an OBJ collision mesh: one per group with faces."""
    return len(obj_groups(path))


def mesh_urdf(name: str, visual: Path, collision: Path, mass: float, inertial: MassProperties) -> str:
    """A one-link URDF: `visual` and `collision` meshes (absolute paths) at scale 1, with the inertial frame at
    the centre of mass turned to the principal axes (loaded with global scaling, which scales both)."""
    roll, pitch, yaw = pb.getEulerFromQuaternion(inertial.axes)
    x, y, z = inertial.centre
    ixx, iyy, izz = inertial.moments
    return f"""<?xml version="1.0"?>
<!-- {name}: generated by graspexp (graspexp.sim.meshes) from {visual.name}; collision: {collision.name}. -->
<robot name="{name}">
  <link name="{name}">
    <inertial>
      <origin xyz="{x:.9g} {y:.9g} {z:.9g}" rpy="{roll:.9g} {pitch:.9g} {yaw:.9g}"/>
      <mass value="{mass:.9g}"/>
      <inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/>
    </inertial>
    <visual><geometry><mesh filename="{visual}"/></geometry></visual>
    <collision><geometry><mesh filename="{collision}"/></geometry></collision>
  </link>
</robot>
"""


def visual_surface(urdf: Path) -> trimesh.Trimesh:
    """The surface of a URDF's root link from its visual geometry (meshes with their scale, boxes, spheres,
    cylinders, each at its origin), in that link's frame at scale 1; welded, so closed where the source is."""
    pieces = []
    for shape, transform in _root_shapes(urdf, "visual"):
        piece = _geometry(shape, urdf)
        piece.apply_transform(transform)
        pieces.append(piece)
    surface = trimesh.util.concatenate(pieces)
    surface.merge_vertices(merge_tex=True, merge_norm=True)
    return surface


def collision_parts(urdf: Path) -> list[np.ndarray]:
    """The points of each convex hull PyBullet makes of a URDF's root link's collision geometry, in that link's
    frame at scale 1: one per group of an OBJ mesh (a decomposition's hulls), one per other mesh file, box,
    sphere or cylinder, each with its scale and at its origin."""
    parts = []
    for shape, transform in _root_shapes(urdf, "collision"):
        if shape.tag == "mesh" and Path(shape.get("filename", "")).suffix.lower() == ".obj":
            scale = _floats(shape.get("scale"), 3, 1.0)
            groups = [vertices * scale for vertices, _ in obj_groups(find_mesh(shape.get("filename", ""), urdf))]
        else:
            groups = [np.asarray(_geometry(shape, urdf).vertices)]
        parts += [trimesh.transform_points(vertices, transform) for vertices in groups]
    return parts


def _root_shapes(urdf: Path, kind: str) -> Iterator[tuple[ET.Element, np.ndarray]]:
    """The shapes (box, sphere, cylinder, mesh elements) of the `kind` (visual or collision) elements of a URDF's
    root link, each with its origin as a 4 x 4 transform in the link's frame."""
    robot = ET.fromstring(urdf.read_bytes().strip(b" \t\r\n\0"))
    children = {joint.find("child").get("link") for joint in robot.iter("joint") if joint.find("child") is not None}
    root = next(link for link in robot.iter("link") if link.get("name") not in children)
    for element in root.iter(kind):
        geometry = element.find("geometry")
        if geometry is None or len(geometry) == 0:
            continue
        origin = element.find("origin")
        xyz = _floats(origin.get("xyz") if origin is not None else None, 3, 0.0)
        rpy = _floats(origin.get("rpy") if origin is not None else None, 3, 0.0)
        transform = trimesh.transformations.euler_matrix(*rpy, axes="sxyz")
        transform[:3, 3] = xyz
        yield geometry[0], transform


def _geometry(shape: ET.Element, urdf: Path) -> trimesh.Trimesh:
    if shape.tag == "box":
        return trimesh.creation.box(extents=_floats(shape.get("size"), 3, 1.0))
    if shape.tag == "sphere":
        return trimesh.creation.icosphere(subdivisions=3, radius=float(shape.get("radius")))
    if shape.tag == "cylinder":
        return trimesh.creation.cylinder(radius=float(shape.get("radius")), height=float(shape.get("length")),
                                         sections=64)
    path = find_mesh(shape.get("filename", ""), urdf)  # check_urdf made sure it exists
    mesh = trimesh.load(path, force="mesh")
    mesh.apply_scale(_floats(shape.get("scale"), 3, 1.0))
    return mesh


def _floats(text: str | None, count: int, default: float) -> list[float]:
    return [float(v) for v in text.split()] if text else [default] * count


def area_points(triangles: np.ndarray, shares: np.ndarray, rng: np.random.Generator, count: int) \
        -> tuple[np.ndarray, np.ndarray]:
    """`count` points uniform by area over `triangles` ((f, 3, 3), each its share of the area in `shares`), and
    the index of each point's triangle."""
    faces = rng.choice(len(triangles), size=count, p=shares)
    r1, r2 = np.sqrt(rng.uniform(size=(count, 1))), rng.uniform(size=(count, 1))
    corners = triangles[faces]
    return (1.0 - r1) * corners[:, 0] + r1 * (1.0 - r2) * corners[:, 1] + r1 * r2 * corners[:, 2], faces


BRIDGE = 0.002  # m: PyBullet pads every hull by its collision margin (1 mm), so hulls this close touch in the physics


@dataclass(frozen=True, eq=False)
class ConvexHulls:
    """A collision shape as PyBullet makes it: convex hulls, the solid their union. Their boundary `triangles`
    (f, 3, 3, m) with unit outward `normals` (f, 3), the hull of each triangle (`hull_of`, f) and each hull's face
    planes (`planes`, (h, p, 4): unit outward normal n and offset d, a point x inside where n.x < d; padded with
    planes every point satisfies)."""

    triangles: np.ndarray
    normals: np.ndarray
    hull_of: np.ndarray
    planes: np.ndarray

    @classmethod
    def of(cls, parts: list[np.ndarray]) -> ConvexHulls:
        """The hulls of these point sets (m); a set that spans no volume (a flat or degenerate OBJ group) makes
        none, as it adds no solid."""
        hulls = [hull for hull in map(_hull, parts) if hull is not None]
        triangles = [np.asarray(hull.triangles) for hull in hulls]
        normals = [np.asarray(hull.face_normals) for hull in hulls]
        size = max((len(n) for n in normals), default=1)
        planes = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (len(hulls), size, 1))
        for k, (corners, n) in enumerate(zip(triangles, normals)):
            planes[k, :len(n), :3] = n
            planes[k, :len(n), 3] = np.einsum("ij,ij->i", n, corners[:, 0])
        return cls(np.concatenate(triangles or [np.zeros((0, 3, 3))]), np.concatenate(normals or [np.zeros((0, 3))]),
                   np.repeat(np.arange(len(hulls)), [len(n) for n in normals]).astype(int), planes)

    def transformed(self, transform: np.ndarray) -> ConvexHulls:
        """The same hulls moved by a rigid 4 x 4 `transform`."""
        rotation, shift = transform[:3, :3], transform[:3, 3]
        normals = self.planes[:, :, :3] @ rotation.T
        offsets = self.planes[:, :, 3] + normals @ shift
        return ConvexHulls(self.triangles @ rotation.T + shift, self.normals @ rotation.T, self.hull_of,
                           np.concatenate([normals, offsets[:, :, None]], axis=2))

    @cached_property
    def shares(self) -> np.ndarray:
        """Each triangle's share of the hulls' total boundary area."""
        areas = np.linalg.norm(np.cross(self.triangles[:, 1] - self.triangles[:, 0],
                                        self.triangles[:, 2] - self.triangles[:, 0]), axis=1)
        return areas / areas.sum()

    def inside(self, points: np.ndarray, depth: float = 0.0) -> np.ndarray:
        """Per point (n, 3): whether it lies inside a hull, deeper than `depth` (m) under its boundary."""
        distances = np.einsum("hpk,nk->nhp", self.planes[:, :, :3], points) - self.planes[None, :, :, 3]
        return (distances.max(axis=2) < -depth).any(axis=1)

    def draw(self, rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`count` points uniform by area over the hulls' boundaries, their outward normals and whether each is on
        the outer surface: inside no other hull, and the point `BRIDGE` out along its normal in none either (so
        not on a face two hulls share or across a gap the physics closes)."""
        points, faces = area_points(self.triangles, self.shares, rng, count)
        normals = self.normals[faces]
        return points, normals, ~self.inside(points, depth=1e-9) & ~self.inside(points + BRIDGE * normals)

    def surface_points(self, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """`count` points uniform by area on the outer surface and their outward normals: points drawn on the
        hulls' boundaries, those another hull covers dropped and drawn again, the same for the same seed."""
        rng = np.random.default_rng(seed)
        points, normals = np.zeros((0, 3)), np.zeros((0, 3))
        while len(points) < count:
            drawn, facing, outer = self.draw(rng, count)
            points, normals = np.concatenate([points, drawn[outer]]), np.concatenate([normals, facing[outer]])
        return points[:count], normals[:count]

    def exits(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per ray from a boundary point into the solid (origins and unit directions, (n, 3)): the distance (m) to
        where it leaves the union of the hulls, across gaps narrower than `BRIDGE`, and the outward normal there;
        0 and a zero normal for a ray that enters no hull."""
        normals, offsets = self.planes[:, :, :3], self.planes[:, :, 3]
        start = np.einsum("hpk,nk->nhp", normals, origins) - offsets[None]  # n.x - d: <= 0 inside
        along = np.einsum("hpk,nk->nhp", normals, directions)
        with np.errstate(divide="ignore", invalid="ignore"):
            crossing = -start / along  # where the ray crosses each plane
        enter = np.where(along < 0.0, crossing, -np.inf).max(axis=2)
        leave = np.where(along > 0.0, crossing, np.inf).min(axis=2)
        parallel_outside = ((along == 0.0) & (start > 0.0)).any(axis=2)
        leave = np.where(parallel_outside | (leave <= enter), -np.inf, leave)  # rays that miss the hull
        reach = np.zeros(len(origins))
        while True:  # the reach grows through every hull the ray is in before it
            joined = (enter <= reach[:, None] + BRIDGE) & (leave > reach[:, None])
            further = np.where(joined, leave, -np.inf).max(axis=1)
            if not (further > reach).any():
                break
            reach = np.maximum(reach, further)
        last = np.argmax(np.where(np.isclose(leave, reach[:, None], rtol=0.0, atol=1e-12), leave, -np.inf), axis=1)
        rows = np.arange(len(origins))
        plane = np.argmin(np.where(along[rows, last] > 0.0, crossing[rows, last], np.inf), axis=1)
        normal = np.where((reach > 0.0)[:, None], normals[last, plane], 0.0)
        return reach, normal


def _hull(points: np.ndarray) -> trimesh.Trimesh | None:
    """The convex hull of `points`, or None where they span no volume (qhull refuses flat sets); vertices that are
    not finite numbers (some of pybullet_data's random objects have them) are no part of it."""
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) < 4 or np.linalg.matrix_rank(points - points.mean(axis=0), tol=1e-12) < 3:
        return None
    hull = trimesh.convex.convex_hull(points)
    return hull if hull.volume > 1e-15 else None

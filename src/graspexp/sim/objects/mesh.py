"""An object from a mesh file alone (`mesh_object`): read, checked to bound a solid of a graspable size, decomposed
into convex parts for collision, with the mesh's own inertia; loaded through a URDF written into the asset cache."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import trimesh

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.sim.assets import cached_file, resolve_asset
from graspexp.sim.meshes import DECOMPOSITIONS, decompose, mass_properties, mesh_urdf, read_mesh
from graspexp.sim.objects.object_type import ObjectParameters
from graspexp.sim.objects.urdf import UrdfBody
from graspexp.sim.registries import OBJECTS

MIN_SIDE, MAX_SIDE = 0.005, 1.0  # m: a graspable object's largest side, before any_size is needed


def check_size(mesh: trimesh.Trimesh, scale: float, any_size: bool) -> None:
    """A ConfigError naming object.scale unless the mesh, scaled, is the size of something a hand grasps: a mesh
    in millimetres taken as metres otherwise collides with everything and never succeeds, 100 times slower."""
    side = float(max(mesh.extents)) * scale
    if any_size or MIN_SIDE <= side <= MAX_SIDE:
        return
    unit = "mm (object.scale=0.001)" if side > MAX_SIDE else "another unit"
    raise ConfigError("object.scale", scale, f"a scale that makes the mesh {MIN_SIDE * 1000:g} mm to {MAX_SIDE:g} m "
                      f"across; scaled by it, its largest side is {side:.4g} m",
                      f"if the file is in {unit}, set object.scale to convert it to metres; to take this size on "
                      "purpose, object.any_size=true")


@dataclass(frozen=True, kw_only=True)
class MeshParameters(ObjectParameters):
    """What an object from a mesh takes beyond every object's parameters: how its collision shape is made."""

    decomposition: Annotated[str, Spec("the collision shape: coacd, vhacd (PyBullet's V-HACD) or hull (one convex "
                                       "hull)", choices=DECOMPOSITIONS)] = "coacd"
    decomposition_options: Annotated[dict[str, Any] | None, Spec(
        "keyword arguments of the method (coacd.run_coacd: threshold, ...; pybullet.vhacd: resolution, ...); "
        "null: coacd's threshold 0.1, vhacd's own defaults", allowed="a mapping or null")] = None
    any_size: Annotated[bool, Spec(f"take a mesh whose largest side after scale is under {MIN_SIDE * 1000:g} mm or "
                                   f"over {MAX_SIDE:g} m as it is (false: such a size is an error, as a mesh in mm "
                                   "read as metres would be)")] = False


@dataclass(frozen=True, kw_only=True)
class MeshObjectParameters(MeshParameters):
    mesh: Annotated[str, Spec("the mesh file (OBJ, STL, PLY): a path, or relative to assets/ or pybullet_data")]


@OBJECTS.register("mesh_object")
class MeshObject(UrdfBody):
    """An object from a mesh file alone (OBJ, STL or PLY; in m before `scale`). It must bound a solid. The visual
    is the mesh as given; the collision shape is its convex decomposition (`coacd`, PyBullet's `vhacd`, or
    `hull`: one convex hull), with `decomposition_options` as the method's keyword arguments, cached in
    the asset cache (`cache_dir`, paths.assets) by the mesh's content hash; the inertia is the mesh's own at uniform density, not a box's."""

    Parameters = MeshObjectParameters

    def __init__(self, name: str, cache_dir: str, **parameters: Any) -> None:
        p = MeshObjectParameters(**parameters)
        path = resolve_asset(p.mesh, "object.mesh", "mesh")
        self.mesh = read_mesh(path, "object.mesh", p.mesh)
        check_size(self.mesh, p.scale, p.any_size)
        folder = Path(cache_dir).resolve()
        self.collision, self.decomposed = decompose(self.mesh, path.read_bytes(), path.stem, p.decomposition,
                                                    p.decomposition_options, folder)
        visual = path if path.suffix.lower() in (".obj", ".stl") else \
            cached_file(folder, path.stem, ".obj", trimesh.exchange.obj.export_obj(self.mesh).encode())
        inertial = mass_properties(self.mesh, p.mass)
        text = mesh_urdf(name, visual, self.collision, p.mass, inertial)
        moments = tuple(moment * p.scale**2 for moment in inertial.moments)  # the same mass, scaled: inertia ~ s^2
        super().__init__(urdf=cached_file(folder, path.stem, ".urdf", text.encode()), name=name, parameters=p,
                         inertia=moments, key="object.mesh")
        self.source = str(path)

    def surface_mesh(self) -> trimesh.Trimesh:
        """The mesh as given, at its scale."""
        surface = self.mesh.copy()
        surface.apply_scale(self.scale)
        return surface

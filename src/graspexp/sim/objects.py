"""Objects to grasp: a URDF with its scale, mass and friction, resting on the ground plane; a mesh file imported
with a convex decomposition and its own inertia; one of pybullet_data's procedural objects by number."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import trimesh
from pybullet_utils.bullet_client import BulletClient

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.sim.assets import DEFAULT_CACHE, cached_file, check_urdf, resolve_asset
from graspexp.sim.meshes import (
    DECOMPOSITIONS,
    ConvexHulls,
    collision_parts,
    decompose,
    mass_properties,
    mesh_urdf,
    read_mesh,
    visual_surface,
)
from graspexp.sim.pose import Pose
from graspexp.sim.registries import OBJECTS

# What an object's parameters mean and accept, for every object type's Parameters below.
Scale = Annotated[float, Spec("global scaling of the model", gt=0)]
Mass = Annotated[float, Spec("mass", "kg", gt=0)]
LateralFriction = Annotated[float, Spec("friction coefficient", ge=0)]
SpinningFriction = Annotated[float, Spec("torsional friction", "m", ge=0)]
RollingFriction = Annotated[float, Spec("rolling friction", "m", ge=0)]
RestRpy = Annotated[tuple[float, float, float] | None, Spec(
    "the orientation it is dropped in; null: dropped in a random orientation drawn from rest_seed and settled "
    "until at rest", "rad", allowed="a list of 3 numbers or null")]
RestSeed = Annotated[int, Spec("seed of the drop when rest_rpy is null (not the run's seed: the object rests the "
                               "same way in every run)", ge=0, le=2**32 - 1)]
ApproachDepth = Annotated[float | None, Spec(
    "where a grasp's TCP stops past the centre (negative: short of it); null: a fifth of its height at rest, "
    "short of the centre", "m", allowed="a number or null")]
Symmetry = Annotated[int, Spec("n-fold symmetry about its vertical at rest (features=symmetric)", ge=1)]
Name = Annotated[str, Spec("the name runs and datasets use")]
CacheDir = Annotated[str, Spec("folder of generated files (decompositions, URDFs), shared by runs and workers; "
                               "the YAML sets ${paths.outputs}/assets")]
DEPTH_PER_HEIGHT = -0.2  # approach_depth null: the TCP stops a fifth of the height at rest short of the centre
# (the cube's 5 cm give its -0.01 m)


@dataclass(frozen=True, kw_only=True)
class ObjectParameters:
    """The parameters every object type takes, declared once: a type's own `Parameters` subclass this and add
    theirs, or give one another default (the registry, the config schema and the reference read the fields)."""

    scale: Scale = 1.0
    mass: Mass = 0.1
    lateral_friction: LateralFriction = 1.0
    spinning_friction: SpinningFriction = 0.1
    rolling_friction: RollingFriction = 0.0
    rest_rpy: RestRpy = None
    rest_seed: RestSeed = 0
    approach_depth: ApproachDepth = None
    symmetry: Symmetry = 1
    name: Name = ""


@dataclass(frozen=True, kw_only=True)
class UrdfObjectParameters(ObjectParameters):
    urdf: Annotated[str, Spec("the object's URDF: a path, or relative to assets/ or pybullet_data")]
    rest_rpy: RestRpy = (0.0, 0.0, 0.0)
    approach_depth: ApproachDepth = -0.01


class GraspObject:
    """A rigid object from a loadable URDF, what every object type is to the world and the samplers.

    `rest_rpy` (rad) is the orientation it is dropped in, so it settles on the face a person would expect
    (the duck stands on its bottom only with roll pi/2); null drops it in a random orientation drawn from
    `rest_seed` and lets it settle until at rest, the same way for every run seed. Mass in kg; friction
    coefficients are unitless. `approach_depth` (m) is where a grasp's TCP stops, past the object's centre
    (negative: short of it): it depends on the object's size (null: a fifth of its height at rest, short of
    the centre), and the protocol can override it. `symmetry`: the object looks the same after 1/n of a turn
    about the vertical it rests with; features=symmetric folds grasp angles by it, and the simulation does not
    read it. PyBullet gives the URDF's collision shapes the inertia of their bounding box at `mass` unless a type
    passes the principal moments (kg m^2) as `inertia`.
    """

    def __init__(self, *, urdf: Path, name: str, parameters: ObjectParameters,
                 inertia: tuple[float, float, float] | None = None) -> None:
        """For an object type's constructor, once its `urdf` is checked and loadable."""
        p = parameters
        self.urdf = urdf
        self.name = p.name or name
        self.scale = float(p.scale)
        self.mass = float(p.mass)
        self.friction = dict(
            lateralFriction=float(p.lateral_friction),
            spinningFriction=float(p.spinning_friction),
            rollingFriction=float(p.rolling_friction),
        )
        self.rest_rpy = None if p.rest_rpy is None else tuple(p.rest_rpy)
        self.rest_seed = int(p.rest_seed)
        self.approach_depth = None if p.approach_depth is None else float(p.approach_depth)
        self.symmetry = int(p.symmetry)
        self._dynamics: dict[str, Any] = {"mass": self.mass, **self.friction}
        if inertia is not None:  # in the same call: a mass alone makes PyBullet recompute the bounding-box inertia
            self._dynamics["localInertiaDiagonal"] = list(inertia)
        self._surface: trimesh.Trimesh | None = None
        self._hulls: ConvexHulls | None = None
        self.body = -1
        self._com_in_frame = self._frame_in_com = Pose((0.0, 0.0, 0.0))

    def drop_orientation(self) -> tuple[float, float, float, float]:
        """The orientation it is dropped in before it settles: `rest_rpy`, or a uniform random one from
        `rest_seed`."""
        if self.rest_rpy is not None:
            return Pose.from_xyz_rpy((0.0, 0.0, 0.0), self.rest_rpy).orientation
        q = np.random.default_rng([self.rest_seed]).normal(size=4)
        return tuple((q / np.linalg.norm(q)).tolist())

    def settled(self, height: float) -> None:
        """Told its height at rest (m), it derives the approach depth when none was given."""
        if self.approach_depth is None:
            self.approach_depth = DEPTH_PER_HEIGHT * height

    def surface_mesh(self) -> trimesh.Trimesh:
        """The object's surface in its URDF base frame at its scale (m), from the URDF's visual geometry: what a
        sampler ray-casts. Closed where the source mesh is."""
        if self._surface is None:
            self._surface = self._unscaled_surface()
            self._surface.apply_scale(self.scale)
        return self._surface.copy()

    def _unscaled_surface(self) -> trimesh.Trimesh:
        return visual_surface(self.urdf)

    def collision_hulls(self) -> ConvexHulls:
        """The convex hulls PyBullet collides (the URDF's collision geometry: a decomposition's hulls, primitives)
        in its URDF base frame at its scale (m), the frame of `surface_mesh()`: what the fingers touch."""
        if self._hulls is None:
            self._hulls = ConvexHulls.of([points * self.scale for points in collision_parts(self.urdf)])
            if len(self._hulls.triangles) == 0:
                raise ConfigError("object.urdf", str(self.urdf), "a URDF with collision geometry (what the fingers "
                                  "touch)", "its root link has no collision shape that encloses a volume")
        return self._hulls

    def surface_points(self, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """`count` points (m, (count, 3), the frame of `surface_mesh()`) uniform by area on the outer surface of
        the collision hulls, with their unit outward normals (count, 3): the surface the physics has, not the
        visual one, the same for the same seed."""
        return self.collision_hulls().surface_points(count, seed)

    def load(self, client: BulletClient, frame: Pose) -> int:
        """Load with its URDF frame at `frame`; returns the body id."""
        self.body = client.loadURDF(
            str(self.urdf), frame.position, frame.orientation, globalScaling=self.scale
        )
        client.changeDynamics(self.body, -1, **self._dynamics)
        info = client.getDynamicsInfo(self.body, -1)
        self._com_in_frame = Pose(tuple(info[3]), tuple(info[4]))  # read once: frame() runs at every check
        self._frame_in_com = self._com_in_frame.inverse()
        return self.body

    def place(
        self,
        client: BulletClient,
        frame: Pose,
        linear_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
        angular_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Move the object's URDF frame to `frame`, with this velocity (PyBullet places the centre of mass)."""
        com = frame * self._com_in_frame
        client.resetBasePositionAndOrientation(self.body, com.position, com.orientation)
        client.resetBaseVelocity(self.body, linear_velocity, angular_velocity)

    def frame(self, client: BulletClient) -> Pose:
        """The object's URDF frame now (PyBullet reports the centre of mass frame; this undoes that)."""
        return Pose(*client.getBasePositionAndOrientation(self.body)) * self._frame_in_com


@OBJECTS.register("urdf_object")
class UrdfObject(GraspObject):
    """A rigid object loaded from a URDF."""

    Parameters = UrdfObjectParameters

    def __init__(self, **parameters: Any) -> None:
        p = UrdfObjectParameters(**parameters)
        path = resolve_asset(p.urdf, "object.urdf")
        check_urdf("object.urdf", p.urdf, path)
        super().__init__(urdf=path, name=path.stem, parameters=p)


@dataclass(frozen=True, kw_only=True)
class RandomObjectParameters(ObjectParameters):
    index: Annotated[int, Spec("which object: random_urdfs/<index, 3 digits>", ge=0, le=999)]
    scale: Scale = 0.5


@OBJECTS.register("random_urdf")
class RandomObject(GraspObject):
    """One of pybullet_data's 1000 procedural objects (`random_urdfs/000` to `999`): a few convex blobs fused,
    0.1 kg in the file. Otherwise as a URDF object."""

    Parameters = RandomObjectParameters

    def __init__(self, **parameters: Any) -> None:
        p = RandomObjectParameters(**parameters)
        number = f"{int(p.index):03d}"
        path = resolve_asset(f"random_urdfs/{number}/{number}.urdf", "object.index")
        check_urdf("object.index", p.index, path)
        super().__init__(urdf=path, name=f"random_{p.index}", parameters=p)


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
    cache_dir: CacheDir = DEFAULT_CACHE
    any_size: Annotated[bool, Spec(f"take a mesh whose largest side after scale is under {MIN_SIDE * 1000:g} mm or "
                                   f"over {MAX_SIDE:g} m as it is (false: such a size is an error, as a mesh in mm "
                                   "read as metres would be)")] = False


@dataclass(frozen=True, kw_only=True)
class MeshObjectParameters(MeshParameters):
    mesh: Annotated[str, Spec("the mesh file (OBJ, STL, PLY): a path, or relative to assets/ or pybullet_data")]


@OBJECTS.register("mesh_object")
class MeshObject(GraspObject):
    """An object from a mesh file alone (OBJ, STL or PLY; in m before `scale`). It must bound a solid. The visual
    is the mesh as given; the collision shape is its convex decomposition (`coacd`, PyBullet's `vhacd`, or
    `hull`: one convex hull), with `decomposition_options` as the method's keyword arguments, cached in
    `cache_dir` by the mesh's content hash; the inertia is the mesh's own at uniform density, not a box's."""

    Parameters = MeshObjectParameters

    def __init__(self, **parameters: Any) -> None:
        p = MeshObjectParameters(**parameters)
        path = resolve_asset(p.mesh, "object.mesh", "mesh")
        self.mesh = read_mesh(path, "object.mesh", p.mesh)
        check_size(self.mesh, p.scale, p.any_size)
        source = path.read_bytes()
        folder = Path(p.cache_dir).resolve()
        self.collision, self.decomposed = decompose(self.mesh, source, path.stem, p.decomposition,
                                                    p.decomposition_options, folder)
        visual = path if path.suffix.lower() in (".obj", ".stl") else \
            cached_file(folder, path.stem, ".obj", trimesh.exchange.obj.export_obj(self.mesh).encode())
        inertial = mass_properties(self.mesh, p.mass)
        text = mesh_urdf(p.name or path.stem, visual, self.collision, p.mass, inertial)
        moments = tuple(moment * p.scale**2 for moment in inertial.moments)  # the same mass, scaled: inertia ~ s^2
        super().__init__(urdf=cached_file(folder, path.stem, ".urdf", text.encode()), name=path.stem, parameters=p,
                         inertia=moments)

    def _unscaled_surface(self) -> trimesh.Trimesh:
        return self.mesh.copy()


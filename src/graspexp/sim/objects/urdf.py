"""Objects from a URDF: any URDF (`urdf_object`), or one of pybullet_data's 1000 procedural objects by number
(`random_urdf`). The URDF's base frame is the object's frame; its visual geometry is the surface samplers read, its
collision geometry what the fingers touch."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import trimesh
from pybullet_utils.bullet_client import BulletClient

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.sim.assets import check_urdf, resolve_asset
from graspexp.sim.meshes import ConvexHulls, collision_parts, visual_surface
from graspexp.sim.objects.object_type import ApproachDepth, ObjectParameters, ObjectType, RestRpy, Scale
from graspexp.sim.pose import Pose
from graspexp.sim.registries import OBJECTS

RANDOM_OBJECTS = 1000  # pybullet_data's random_urdfs/000 to 999


class UrdfBody(ObjectType):
    """An object type loaded from a URDF at its scale: `surface_mesh` is the URDF's visual geometry, the hulls its
    collision geometry. A type checks or writes its URDF and passes the loadable file; one with a surface of its own
    (a mesh it was made from) overrides `surface_mesh`."""

    def __init__(self, *, urdf: Path, name: str, parameters: ObjectParameters,
                 inertia: tuple[float, float, float] | None = None, key: str = "object.urdf") -> None:
        super().__init__(name=name, parameters=parameters, inertia=inertia)
        self.urdf = urdf
        self.source = str(urdf)
        self._key = key  # the config key that named the file, for messages
        self._surface: trimesh.Trimesh | None = None
        self._hulls: ConvexHulls | None = None

    def create_body(self, client: BulletClient, frame: Pose) -> int:
        body = client.loadURDF(str(self.urdf), frame.position, frame.orientation, globalScaling=self.scale)
        client.changeDynamics(body, -1, **self.dynamics)
        return body

    def surface_mesh(self) -> trimesh.Trimesh:
        if self._surface is None:
            self._surface = visual_surface(self.urdf)
            self._surface.apply_scale(self.scale)
        return self._surface.copy()

    def collision_hulls(self) -> ConvexHulls:
        if self._hulls is None:
            self._hulls = ConvexHulls.of([points * self.scale for points in collision_parts(self.urdf)])
            if len(self._hulls.triangles) == 0:
                raise ConfigError(self._key, str(self.urdf), "a URDF with collision geometry (what the fingers "
                                  "touch)", "its root link has no collision shape that encloses a volume")
        return self._hulls


@dataclass(frozen=True, kw_only=True)
class UrdfObjectParameters(ObjectParameters):
    urdf: Annotated[str, Spec("the object's URDF: a path, or relative to assets/ or pybullet_data")]
    rest_rpy: RestRpy = (0.0, 0.0, 0.0)
    approach_depth: ApproachDepth = -0.01


@OBJECTS.register("urdf_object")
class UrdfObject(UrdfBody):
    """A rigid object loaded from a URDF."""

    Parameters = UrdfObjectParameters

    def __init__(self, name: str, **parameters: Any) -> None:
        p = UrdfObjectParameters(**parameters)
        path = resolve_asset(p.urdf, "object.urdf")
        check_urdf("object.urdf", p.urdf, path)
        super().__init__(urdf=path, name=name, parameters=p)


@dataclass(frozen=True, kw_only=True)
class RandomObjectParameters(ObjectParameters):
    index: Annotated[int, Spec("which object: random_urdfs/<index, 3 digits>", ge=0, le=RANDOM_OBJECTS - 1)]
    scale: Scale = 0.5


def random_object_name(index: int) -> str:
    """What runs and datasets call procedural object `index`: `random_<index>`, whatever set it is drawn from."""
    return f"random_{int(index)}"


@OBJECTS.register("random_urdf")
class RandomObject(UrdfBody):
    """One of pybullet_data's 1000 procedural objects (`random_urdfs/000` to `999`): a few convex blobs fused,
    0.1 kg in the file. Otherwise as a URDF object."""

    Parameters = RandomObjectParameters

    def __init__(self, name: str, **parameters: Any) -> None:
        p = RandomObjectParameters(**parameters)
        number = f"{int(p.index):03d}"
        path = resolve_asset(f"random_urdfs/{number}/{number}.urdf", "object.index")
        check_urdf("object.index", p.index, path)
        super().__init__(urdf=path, name=name, parameters=p, key="object.index")

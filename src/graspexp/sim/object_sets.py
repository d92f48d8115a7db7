"""Object sets: many objects in one collection, each simulated exactly as a run of that object alone would.

An object option whose type is a set builds an `ObjectSet`: its `members`, each the plain config of one object
(a type of graspexp.sim.objects and all its parameters), named. pybullet_data's 1000 procedural objects split
as its own diverse-object environment does (indices not ending in 0 train, those ending in 0 test); a folder of
meshes; or a list of presets composed by Hydra (conf/object/presets.yaml).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.sim.objects import (
    MeshObjectParameters,
    MeshParameters,
    Name,
    ObjectParameters,
    RandomObjectParameters,
)
from graspexp.sim.registries import OBJECTS

RANDOM_OBJECTS = 1000  # pybullet_data's random_urdfs/000 to 999
MESH_SUFFIXES = (".obj", ".stl", ".ply")
Limit = Annotated[int | None, Spec("the first N members only, for a quick try; null: all", ge=1)]


class ObjectSet:
    """The objects of a set, in order: each member's config (its `name` the member's, as its rows record it), and
    the set's own `name`, which runs use."""

    def __init__(self, name: str, members: Sequence[dict[str, Any]], key: str, value: Any, where: str) -> None:
        if not members:
            raise ConfigError(key, value, f"a set with at least one object ({where})")
        self.name = name
        self.members = tuple(members)


def split_indices(split: str) -> list[int]:
    """pybullet_data's split of its procedural objects: indices not ending in 0 train, those ending in 0 test."""
    return [i for i in range(RANDOM_OBJECTS) if split == "all" or (i % 10 == 0) == (split == "test")]


def _member(kind: str, parameters: Any) -> dict[str, Any]:
    """A member's config as a single-object option composes it: its type and every parameter."""
    return {"type": kind, **{field.name: _plain(getattr(parameters, field.name))
                             for field in dataclasses.fields(parameters)}}


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _shared(parameters: Any, base: type) -> dict[str, Any]:
    """The set's values of the members' own parameters (the fields of `base`)."""
    return {field.name: getattr(parameters, field.name) for field in dataclasses.fields(base)}


@dataclass(frozen=True, kw_only=True)
class RandomSetParameters(ObjectParameters):
    """Which procedural objects, and the members' own parameters."""

    split: Annotated[Literal["all", "train", "test"], Spec(
        "which of the 1000: train (indices not ending in 0, 900), test (ending in 0, 100) or all")] = "all"
    indices: Annotated[list[int] | None, Spec("only these indices (within the split); null: the whole split",
                                              allowed="a list of indices from 0 to 999, or null")] = None
    limit: Limit = None
    scale: Annotated[float, Spec("global scaling of every member", gt=0)] = 0.5
    name: Name = "random_set"


@OBJECTS.register("random_set")
class RandomSet(ObjectSet):
    """pybullet_data's procedural objects as a set: a split, optionally only some indices, optionally the first N;
    each member is `object=random object.index=I` with the set's other parameters."""

    Parameters = RandomSetParameters

    def __init__(self, **parameters: Any) -> None:
        p = RandomSetParameters(**parameters)
        chosen = split_indices(p.split)
        if p.indices is not None:
            outside = [i for i in p.indices if not 0 <= int(i) < RANDOM_OBJECTS]
            if outside:
                raise ConfigError("object.indices", list(p.indices), f"indices from 0 to {RANDOM_OBJECTS - 1}",
                                  f"{outside} are out of range")
            wanted = set(map(int, p.indices))
            chosen = [i for i in chosen if i in wanted]
        chosen = chosen[:p.limit] if p.limit is not None else chosen
        shared = {key: value for key, value in _shared(p, ObjectParameters).items() if key != "name"}
        members = [_member("random_urdf", RandomObjectParameters(**shared, index=i, name=f"random_{i}"))
                   for i in chosen]
        key, value = ("object.indices", list(p.indices)) if p.indices is not None else ("object.split", p.split)
        super().__init__(p.name, members, key, value, f"none of them in split {p.split}")


@dataclass(frozen=True, kw_only=True)
class MeshFolderParameters(MeshParameters):
    """Which folder, and the members' own parameters."""

    folder: Annotated[str, Spec("a folder of meshes: every OBJ, STL and PLY file in it is a member, named by "
                                "its file name")]
    limit: Limit = None
    name: Name = "mesh_folder"


@OBJECTS.register("mesh_folder")
class MeshFolder(ObjectSet):
    """Every mesh in a folder (a downloaded YCB set, say) as a set; each member is `object=mesh object.mesh=FILE`
    with the set's other parameters."""

    Parameters = MeshFolderParameters

    def __init__(self, **parameters: Any) -> None:
        p = MeshFolderParameters(**parameters)
        folder = Path(p.folder)
        if not folder.is_dir():
            raise ConfigError("object.folder", p.folder, "an existing folder of OBJ, STL or PLY files", "not found")
        files = sorted(path for path in folder.iterdir() if path.suffix.lower() in MESH_SUFFIXES)
        files = files[:p.limit] if p.limit is not None else files
        shared = {key: value for key, value in _shared(p, MeshParameters).items() if key != "name"}
        members = [_member("mesh_object", MeshObjectParameters(**shared, mesh=str(path), name=path.stem))
                   for path in files]
        super().__init__(p.name, members, "object.folder", p.folder, "no OBJ, STL or PLY file in it")


@OBJECTS.register("object_list")
class ObjectList(ObjectSet):
    """Objects of any types as a set, each member's config its own option's."""

    def __init__(
        self,
        members: Annotated[Mapping[str, Mapping[str, Any]], Spec(
            "name -> an object's config, as its option composes it (conf/object/presets.yaml includes options "
            "with Hydra's `- /object@members.NAME: OPTION`)", allowed="a mapping of names to object configs")],
        limit: Limit = None,
        name: Name = "objects",
    ) -> None:
        chosen = list(members.values())[:limit] if limit is not None else list(members.values())
        super().__init__(name, [dict(config) for config in chosen], "object.members", dict(members), "none given")

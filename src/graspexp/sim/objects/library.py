"""Libraries of object types: what every object option names, one type or many. A library holds each type as the
plain config of its option (a registered type and all its parameters, named), so a worker builds its own, and the
library's own name, which runs use. A single-object option is a library of that one object; a set is a library of
many: pybullet_data's 1000 procedural objects split as its own diverse-object environment splits them (indices not
ending in 0 train, those ending in 0 test), a folder of meshes, or a list of presets composed by Hydra
(conf/object/presets.yaml). Each type is simulated exactly as a run of it alone would be.

Only this module asks what an option builds; every other reads the library.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec, as_config
from graspexp.sim.meshes import MESH_SUFFIXES
from graspexp.sim.objects.mesh import MeshObjectParameters, MeshParameters
from graspexp.sim.objects.object_type import ObjectParameters
from graspexp.sim.objects.urdf import RANDOM_OBJECTS, RandomObjectParameters, random_object_name
from graspexp.sim.registries import OBJECTS

Limit = Annotated[int | None, Spec("the first N members only, for a quick try; null: all", ge=1)]


def _first(members: list[Any], limit: int | None, where: str) -> list[Any]:
    """The first `limit` members (all for null); a limit beyond them is a mistake, not a smaller set."""
    if limit is not None and limit > len(members):
        raise ConfigError("object.limit", limit, f"at most the {len(members)} objects {where}, or null for all")
    return members[:limit] if limit is not None else members


class ObjectLibrary:
    """Object types by name, in order: each `entry` the config of one type (its `name` the one its rows record),
    and the library's own `name`, which runs use."""

    def __init__(self, name: str, entries: Sequence[Mapping[str, Any]], key: str, value: Any, where: str) -> None:
        if not entries:
            raise ConfigError(key, value, f"a set with at least one object ({where})")
        self.name = name
        self.entries = tuple(dict(entry) for entry in entries)

    def names(self) -> list[str]:
        return [str(entry["name"]) for entry in self.entries]

    def __len__(self) -> int:
        return len(self.entries)

    def store_name(self, stage: str, member: str) -> str:
        """The chunk folder of `member`'s grasps for `stage`: `<stage>-<member>`, so a member's chunks resume
        whatever set they were collected in."""
        return f"{stage}-{member}"


class _OneObject(ObjectLibrary):
    """The library of a single-object option: that object alone, under its own name."""

    def __init__(self, config: Mapping[str, Any]) -> None:
        super().__init__(str(config["name"]), [config], "object", dict(config), "")

    def store_name(self, stage: str, member: str) -> str:
        """The stage's own chunk folder: the job's object is the library."""
        return stage


def library_of(config: Mapping[str, Any]) -> ObjectLibrary:
    """The library an object option's config names: a set's own, or the one object's (built without loading it)."""
    factory = OBJECTS.get(str(config.get("type")))
    if isinstance(factory, type) and issubclass(factory, ObjectLibrary):
        return OBJECTS.build(config)
    return _OneObject(config)


def split_indices(split: str) -> list[int]:
    """pybullet_data's split of its procedural objects: indices not ending in 0 train, those ending in 0 test."""
    return [i for i in range(RANDOM_OBJECTS) if split == "all" or (i % 10 == 0) == (split == "test")]


def _member(kind: str, parameters: Any) -> dict[str, Any]:
    """A member's config as a single-object option composes it: its type and every parameter."""
    return {"type": kind, **as_config(parameters)}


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


@OBJECTS.register("random_set")
class RandomSet(ObjectLibrary):
    """pybullet_data's procedural objects as a set: a split, optionally only some indices, optionally the first N;
    each member is `object=random object.index=I` with the set's other parameters."""

    Parameters = RandomSetParameters

    def __init__(self, name: str, **parameters: Any) -> None:
        p = RandomSetParameters(**parameters)
        chosen = split_indices(p.split)
        if p.indices is not None:
            outside = [i for i in p.indices if not 0 <= int(i) < RANDOM_OBJECTS]
            if outside:
                raise ConfigError("object.indices", list(p.indices), f"indices from 0 to {RANDOM_OBJECTS - 1}",
                                  f"{outside} are out of range")
            wanted = set(map(int, p.indices))
            chosen = [i for i in chosen if i in wanted]
        chosen = _first(chosen, p.limit, f"of split {p.split}" + (" among object.indices" if p.indices else ""))
        shared = _shared(p, ObjectParameters)
        members = [{**_member("random_urdf", RandomObjectParameters(**shared, index=i)), "name": random_object_name(i)}
                   for i in chosen]
        key, value = ("object.indices", list(p.indices)) if p.indices is not None else ("object.split", p.split)
        super().__init__(name, members, key, value, f"none of them in split {p.split}")


@dataclass(frozen=True, kw_only=True)
class MeshFolderParameters(MeshParameters):
    """Which folder, and the members' own parameters."""

    folder: Annotated[str, Spec("a folder of meshes: every OBJ, STL and PLY file in it is a member, named by "
                                "its file name")]
    limit: Limit = None


@OBJECTS.register("mesh_folder")
class MeshFolder(ObjectLibrary):
    """Every mesh in a folder (a downloaded YCB set, say) as a set; each member is `object=mesh object.mesh=FILE`
    with the set's other parameters."""

    Parameters = MeshFolderParameters

    def __init__(self, name: str, **parameters: Any) -> None:
        p = MeshFolderParameters(**parameters)
        folder = Path(p.folder)
        if not folder.is_dir():
            raise ConfigError("object.folder", p.folder, "an existing folder of OBJ, STL or PLY files", "not found")
        files = sorted(path for path in folder.iterdir() if path.suffix.lower() in MESH_SUFFIXES)
        files = _first(files, p.limit, f"in {p.folder}") if files else files
        shared = _shared(p, MeshParameters)
        members = [{**_member("mesh_object", MeshObjectParameters(**shared, mesh=str(path))), "name": path.stem}
                   for path in files]
        super().__init__(name, members, "object.folder", p.folder, "no OBJ, STL or PLY file in it")


@dataclass(frozen=True, kw_only=True)
class ObjectListParameters:
    members: Annotated[Mapping[str, Mapping[str, Any]], Spec(
        "name -> an object's config, as its option composes it (conf/object/presets.yaml includes options "
        "with Hydra's `- /object@members.NAME: OPTION`)", allowed="a mapping of names to object configs")]
    limit: Limit = None


@OBJECTS.register("object_list")
class ObjectList(ObjectLibrary):
    """Objects of any types as a set, each member's config its own option's, named by its key."""

    Parameters = ObjectListParameters

    def __init__(self, name: str, **parameters: Any) -> None:
        p = ObjectListParameters(**parameters)
        chosen = _first(list(p.members.items()), p.limit, "of object.members")
        super().__init__(name, [{**config, "name": key} for key, config in chosen], "object.members", dict(p.members),
                         "none given")

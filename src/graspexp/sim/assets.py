"""Where model files are found (the project's `assets/`, then PyBullet's bundled data), whether one is usable,
and the cache of files graspexp generates (loadable URDF copies, generated hands, mesh decompositions).

PyBullet looks a URDF's mesh up (after dropping a `package://` or `model://` prefix) in the URDF's own folder
and its ancestors, and relative to the working directory; never on the search path `setAdditionalSearchPath`
sets, which only finds the file given to loadURDF. A URDF kept under `assets/` that uses pybullet_data's meshes
names them `package://pybullet_data/...`, and `materialize` makes a loadable copy with every mesh path absolute.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable, Collection
from contextlib import suppress
from pathlib import Path
from typing import Any

import pybullet_data

from graspexp.core.errors import ConfigError, DiskFault

ASSETS_DIR = Path(__file__).resolve().parents[3] / "assets"
DATA_DIR = Path(pybullet_data.getDataPath())
DATA_PREFIX = "package://pybullet_data/"
_MESH_FILENAME = re.compile(r'(<mesh\b[^>]*?\bfilename\s*=\s*")([^"]+)(")')


def resolve_asset(name: str, key: str, kind: str = "URDF") -> Path:
    """An absolute path for `name`: as given, under `assets/`, or under pybullet_data."""
    for path in (Path(name), ASSETS_DIR / name, DATA_DIR / name):
        if path.is_file():
            return path.resolve()
    raise ConfigError(key, name, f"an existing {kind} file: a path, or relative to assets/ or pybullet_data",
                      f"not found as given, under {ASSETS_DIR} or under {DATA_DIR}")


def find_mesh(name: str, model: Path) -> Path | None:
    """Where PyBullet finds the mesh `name` that the file `model` names (`package://pybullet_data/...`: in the
    installed pybullet_data, after `materialize`), or None."""
    if name.startswith(DATA_PREFIX):
        candidates = [DATA_DIR / name.removeprefix(DATA_PREFIX)]
    else:
        relative = Path(name.removeprefix("package://").removeprefix("model://"))
        candidates = [relative] if relative.is_absolute() else [folder / relative for folder in model.parents]
    return next((path.resolve() for path in candidates if path.is_file()), None)


def parse_model(key: str, value: str, path: Path, root: str) -> ET.Element:
    """The file's XML tree, whose root element must be `root` (robot for URDF, sdf for SDF). PyBullet's own
    parser tolerates blank or NUL padding; so does this."""
    kind = "URDF" if root == "robot" else root.upper()
    try:
        tree = ET.fromstring(path.read_bytes().strip(b" \t\r\n\0"))
    except ET.ParseError as error:
        raise ConfigError(key, value, f"a {kind} file that parses as XML", f"{path}: {error}") from error
    if tree.tag != root:
        raise ConfigError(key, value, f"a {kind} file, whose root element is <{root}>", f"{path} has <{tree.tag}>")
    return tree


def check_urdf(key: str, value: str, path: Path, joints: Collection[str] = ()) -> None:
    """The file parses as a URDF, every mesh it names exists where PyBullet (after `materialize`) looks, and it
    has `joints`."""
    robot = parse_model(key, value, path, "robot")
    for mesh in robot.iter("mesh"):
        name = mesh.get("filename", "")
        if find_mesh(name, path) is None:
            raise ConfigError(key, value, "a URDF whose mesh files exist", f"{path} names the missing mesh {name}")
    check_joints(path, {joint.get("name") for joint in robot.iter("joint")}, joints)


def check_joints(path: Path, found: Collection[str], joints: Collection[str]) -> None:
    missing = sorted(set(joints) - set(found))
    if missing:
        raise ConfigError("gripper.finger_joints", missing, f"joints of {path.name}: {sorted(found)}")


def materialize(path: Path, cache_dir: Path) -> Path:
    """A URDF PyBullet can load from anywhere: `path` itself when it names no `package://pybullet_data/` mesh,
    else a copy in `cache_dir` with every mesh path made absolute (content-addressed, so every worker and run
    that needs the same copy shares one file)."""
    text = path.read_text()
    if DATA_PREFIX not in text:
        return path

    def absolute(match: re.Match[str]) -> str:
        found = find_mesh(match.group(2), path)  # check_urdf has made sure every mesh is found
        return f"{match.group(1)}{found}{match.group(3)}"

    return cached_file(cache_dir, path.stem, ".urdf", _MESH_FILENAME.sub(absolute, text).encode())


def content_hash(*parts: bytes | str) -> str:
    """A short hex digest naming a cached file after everything it is made from."""
    digest = hashlib.sha256()
    for part in parts:
        digest.update(part.encode() if isinstance(part, str) else part)
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def cached_file(cache_dir: Path, stem: str, suffix: str, content: bytes) -> Path:
    """`content` as `cache_dir/<stem>.<hash of content><suffix>`, written once. The write goes to a temp file
    of its own and is renamed into place, so parallel workers and sweep jobs writing the same file at once each
    leave it whole."""
    return cache_path(cache_dir, f"{stem}.{content_hash(content)}{suffix}", lambda tmp: tmp.write_bytes(content))


def cache_path(cache_dir: Path, name: str, write: Callable[[Path], Any]) -> Path:
    """`cache_dir/name`, made by `write(tmp)` unless it exists (atomically, as `cached_file`)."""
    target = cache_dir / name
    if target.is_file():
        return target
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
        handle, tmp_name = tempfile.mkstemp(dir=cache_dir, prefix=f".{target.stem}.", suffix=target.suffix)
        os.close(handle)
        tmp = Path(tmp_name)
        try:
            write(tmp)
            tmp.chmod(0o644)  # mkstemp makes it private; the cache is shared
            os.replace(tmp, target)
        finally:
            with suppress(OSError):
                tmp.unlink(missing_ok=True)
    except OSError as error:
        raise DiskFault(f"writing {name} into the asset cache {cache_dir} failed "
                        f"({error.strerror or error})") from error
    return target

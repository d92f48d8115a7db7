"""Where URDFs are found: the project's `assets/`, then PyBullet's bundled data."""

from __future__ import annotations

from pathlib import Path

from graspexp.errors import ConfigError

ASSETS_DIR = Path(__file__).resolve().parents[2] / "assets"


def resolve_asset(name: str, key: str, search: list[Path]) -> Path:
    """An absolute path for `name`: as given, under `assets/`, or under one of `search`."""
    candidates = [Path(name), ASSETS_DIR / name, *(root / name for root in search)]
    for path in candidates:
        if path.is_file():
            return path.resolve()
    raise ConfigError(key, name, "a URDF file path, relative to assets/ or pybullet_data")

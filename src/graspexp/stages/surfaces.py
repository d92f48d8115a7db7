"""Objects' surfaces beside the grasps simulated on them, so a geometry model learns and scores without the simulator.

Each object a stage simulates gets `surfaces/<object>.npz` in the run directory: SURFACE_POINTS points uniform
over the outer surface of what the hand touches (its collision geometry), their normals and the vertical of
the object at rest, all in the object's frame, the frame the dataset's grasp poses are recorded in.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from graspexp.core.errors import ConfigError
from graspexp.dataset import SURFACE_PREFIX
from graspexp.learn.geometry import Surface, load_surfaces, surface_path, surface_step, with_surface_columns
from graspexp.stages.scene import Scene

log = logging.getLogger("graspexp")
SURFACE_POINTS = 2048  # enough for 6 x 6 occupancy cells of a hand-sized box on a 5 cm object; 96 kB a file


def write_surfaces(scenes: Sequence[Scene], folder: Path) -> dict[str, Surface]:
    """Each scene's object's surface, written under `folder` (once: a resumed run keeps its file)."""
    surfaces = {}
    for scene in scenes:
        path = surface_path(folder, scene.object.name)
        if path.is_file():
            try:
                surfaces[scene.object.name] = Surface.load(path, "hydra.run.dir")
                continue
            except ConfigError:  # the run's own file, damaged: made again below
                log.warning("%s is damaged; written again", path)
        points, normals = scene.object.surface_points(SURFACE_POINTS, scene.settings.seed)
        surfaces[scene.object.name] = surface = Surface.at_rest(points, normals, scene.rest_rpy)
        path.parent.mkdir(parents=True, exist_ok=True)
        surface.save(path)
    return surfaces


def described(rows: pd.DataFrame, model_or_features: Any, surfaces: dict[str, Surface] | Path, key: str) \
        -> pd.DataFrame:
    """`rows` as a model reads them: with the `surface_*` columns for a geometry model (from `surfaces`, or the
    files in that folder), unchanged for a pose one."""
    step = surface_step(model_or_features)
    if step is None:
        return rows
    if isinstance(surfaces, Path):
        surfaces = load_surfaces(surfaces, [str(obj) for obj in rows["object"].unique()], key)
    return with_surface_columns(rows, step, surfaces)


def without_surface_columns(rows: pd.DataFrame) -> pd.DataFrame:
    """`rows` as files keep them: the `surface_*` columns are made again from the surfaces beside them."""
    return rows.drop(columns=[column for column in rows.columns if column.startswith(SURFACE_PREFIX)])

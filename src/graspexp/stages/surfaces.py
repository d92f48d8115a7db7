"""Objects' clouds beside the grasps simulated on them, so a geometry model learns and scores without the simulator.

Each object a stage simulates gets `surfaces/<object>.npz` in the run directory: SURFACE_POINTS points uniform
over the outer surface of what the hand touches (its collision geometry), their normals and the vertical of
the object at rest, all in the object's frame, the frame the dataset's grasp poses are recorded in. With a camera
(camera=side, top, circle) it also gets `views/<object>.npz`: the cloud the camera's views gave, in that frame too,
and beside it in the world frame (`world_points`, `world_normals`), the depth images (`depth`: float16, metres; 0
where the object is not), the cameras' positions (`eyes`) and the point they aimed at (`target`), in the world;
the cameras' positions in the object's frame are the cloud's `viewpoints`.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from graspexp.core.clouds import NORMAL_NEIGHBOURS
from graspexp.core.errors import ConfigError
from graspexp.dataset import SURFACE_PREFIX
from graspexp.learn.geometry import (
    SOURCES,
    Surface,
    cloud_source,
    load_surfaces,
    surface_path,
    surface_step,
    with_surface_columns,
)
from graspexp.sim.camera import Observation
from graspexp.stages.scene import Scene

log = logging.getLogger("graspexp")
SURFACE_POINTS = 2048  # enough for 6 x 6 occupancy cells of a hand-sized box on a 5 cm object; 96 kB a file
Clouds = Mapping[str, Mapping[str, Surface]]  # source (surface, view) -> object -> its cloud


def write_clouds(scenes: Sequence[Scene], folder: Path) -> dict[str, dict[str, Surface]]:
    """Each scene's object's surface, and with a camera its view, written under `folder` (once: a resumed run keeps
    its files)."""
    clouds: dict[str, dict[str, Surface]] = {"surface": {}}
    if scenes and scenes[0].camera is not None:
        clouds["view"] = {}
    for scene in scenes:
        for source in clouds:
            name = scene.object.name
            path = surface_path(folder, name, source)
            if path.is_file():
                try:
                    clouds[source][name] = Surface.load(path, "hydra.run.dir")
                    continue
                except ConfigError:  # the run's own file, damaged: made again below
                    log.warning("%s is damaged; written again", path)
            path.parent.mkdir(parents=True, exist_ok=True)
            clouds[source][name] = _made(scene, source, path)
    return clouds


def _made(scene: Scene, source: str, path: Path) -> Surface:
    """The `source` cloud of a scene's object, saved at `path`."""
    if source == "surface":
        points, normals = scene.object.surface_points(SURFACE_POINTS, scene.settings.seed)
        surface = Surface.at_rest(points, normals, scene.rest_rpy)
        surface.save(path)
        return surface
    rest = scene.rest.pose
    return save_view(scene.observation("features.source=view"), rest.position, rest.orientation, path)


def save_view(seen: Observation, position: Sequence[float], orientation: Sequence[float], path: Path) -> Surface:
    """A camera's views saved at `path`: their cloud in the frame at `position` and `orientation` (world), with the
    world's cloud, the depth images, the eyes and the target beside it."""
    surface = Surface.in_frame(seen.points, seen.normals, position, orientation, seen.eyes)
    surface.save(path, depth=seen.depth.astype(np.float16), eyes=seen.eyes, target=np.asarray(seen.target),
                 world_points=seen.points, world_normals=seen.normals)
    return surface


def described(rows: pd.DataFrame, model_or_features: Any, clouds: Clouds | Path, key: str,
              source: str | None = None, leave_out_thin: bool = False) -> pd.DataFrame:
    """`rows` as a model reads them: with the `surface_*` columns for a geometry model, from the clouds it reads
    (its own source, or `source`: evaluate.source), given or in the files in that folder; unchanged for a pose
    one. A cloud too thin to describe a grasp on (a view that saw little of its object) is a ConfigError naming
    `key`; with `leave_out_thin` (training rows) its object's rows are left out with a warning naming it, as a
    set's member that cannot be prepared, unless every object's is."""
    step = surface_step(model_or_features)
    if step is None:
        return rows
    source = cloud_source(step, source)
    objects = [str(obj) for obj in rows["object"].unique()]
    if isinstance(clouds, Path):
        surfaces = load_surfaces(clouds, objects, key, source)
    elif source not in clouds:
        raise ConfigError("camera", "none", f"a depth camera (camera=side, top or circle) for a model whose features "
                          f"read the {source} cloud", "or evaluate.source=surface to score it on the full surface")
    else:
        surfaces = clouds[source]
    counts = {obj: len(surfaces[obj].points) for obj in objects}
    thin = {obj: count for obj, count in counts.items() if count < NORMAL_NEIGHBOURS}
    if thin and (not leave_out_thin or len(thin) == len(objects)):
        named = ", ".join(f"{obj} ({count})" for obj, count in sorted(thin.items())[:5])
        raise ConfigError(key, str(clouds) if isinstance(clouds, Path) else source,
                          f"{source} clouds of at least {NORMAL_NEIGHBOURS} points to describe grasps on; "
                          f"{len(thin)} of {len(objects)} objects' hold fewer: {named}",
                          "a camera nearer its objects, or camera.calibrate=true for a noise that moves the cloud")
    for obj, count in sorted(thin.items()):
        log.warning("object %s left out of the rows: its %s cloud holds %d points, fewer than the %d a grasp is "
                    "described on", obj, source, count, NORMAL_NEIGHBOURS)
    return with_surface_columns(rows[~rows["object"].astype(str).isin(list(thin))], step, surfaces)


def check_source(scene: Scene, features_or_model: Any, key: str, override: str | None = None,
                 folder: Path | None = None) -> None:
    """A ConfigError naming `key` before anything is simulated when geometry features would read views the job has
    no camera for and the dataset's `folder` (train.dataset's) has none beside it."""
    step = surface_step(features_or_model)
    if step is None or cloud_source(step, override) != "view" or scene.camera is not None:
        return
    if folder is not None and (folder / SOURCES["view"]).is_dir():
        return
    raise ConfigError("evaluate.source" if override else key, "view", f"a job with a depth camera: camera=none sees "
                      f"nothing (one of {', '.join(SOURCES)})", "add camera=side (or top, circle)")


def without_surface_columns(rows: pd.DataFrame) -> pd.DataFrame:
    """`rows` as files keep them: the `surface_*` columns are made again from the surfaces beside them."""
    return rows.drop(columns=[column for column in rows.columns if column.startswith(SURFACE_PREFIX)])

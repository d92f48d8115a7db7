"""Tables of objects in a job (scene=pile or packed): what every stage on tables checks before anything runs, the
specs it sends to the workers, and the collection on tables (collect.tables): candidates drawn on each table's view,
each tried from the table as it settled, and each table's view written beside the dataset (views/<table>.npz, in the
world's frame, the frame its rows' poses are in), so a geometry model learns from the table's cloud, neighbours and
all.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from graspexp.core.errors import ConfigError
from graspexp.core.settings import declared_fields
from graspexp.execution.driver import Part, run_parts
from graspexp.learn.geometry import surface_path, surface_step
from graspexp.sim.clutter import ClutterScene
from graspexp.sim.registries import SAMPLERS, SCENES
from graspexp.sim.tables import TABLE_STREAM, TableGrasps, TableGraspsSpec, table_task
from graspexp.stages.job import Job
from graspexp.stages.scene import Scene
from graspexp.stages.surfaces import save_view

log = logging.getLogger("graspexp")
TABLES = "tables"  # the chunk folder of a collection on tables
WORLD = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))  # a table's frame: the world's


def check_tables(scene: Scene, wanted_by: str, members: int, widen: str) -> ClutterScene:
    """The table the job's settings build, seen by a camera whose crop holds it, with a sampler that draws on the
    camera's view, of no more objects than the `members` of the set it draws from without repetition; a ConfigError
    naming the key otherwise (`wanted_by`: what needs them; `widen`: how to draw from more)."""
    s = scene.settings
    table = SCENES.build(s.scene)
    if table is None:
        raise ConfigError("scene", s.scene.get("name", s.scene["type"]), f"a table of several objects for "
                          f"{wanted_by}: scene=pile or scene=packed")
    if scene.camera is None:
        raise ConfigError("camera", s.camera.get("name", "none"), f"a depth camera for {wanted_by} (camera=side, top "
                          "or circle): its candidates are drawn on the table it sees")
    if "view" not in declared_fields(SAMPLERS.get(s.sampler["type"])):
        raise ConfigError("sampler", s.sampler.get("name", s.sampler["type"]), f"a sampler that draws on the camera's "
                          f"view for {wanted_by} (view_antipodal or view_normal)")
    if scene.camera.p.workspace < table.p.workspace:
        raise ConfigError("camera.workspace", scene.camera.p.workspace, f"at least scene.workspace "
                          f"({table.p.workspace} m): the camera crops its cloud to it")
    if table.p.objects > members:
        raise ConfigError("scene.objects", table.p.objects, f"at most {members}: the tables draw from {members} "
                          "objects without repetition", f"lower it, or {widen}")
    return table


def table_fields(scene: Scene, objects: Mapping[str, Any]) -> dict[str, Any]:
    """What every table spec of the job holds, its tables drawn from the object set `objects`."""
    return {**scene.trial_fields(objects), "scene": scene.settings.scene}


def table_grasps_spec(scene: Scene) -> TableGraspsSpec:
    """The job's collection on tables: collect.num_grasps candidates on each table of its object set."""
    s = scene.settings
    return TableGraspsSpec(**table_fields(scene, s.object), grasps=s.collect.num_grasps)


def collected_on_tables(job: Job, stop: threading.Event | None = None) -> pd.DataFrame:
    """The rows of collect.tables tables, from the job's chunk store, simulated on its executor as they are missing."""
    spec = table_grasps_spec(job.scene)
    store = job.resumed_store(TABLES, TABLE_STREAM, spec)
    ids = list(range(job.settings.collect.tables))
    return run_parts([Part(spec, ids, store)], table_task, job.executor, job.settings.collect.progress and stop is None,
                     stop=stop, unit=("table", "scene"))[0]


def write_table_views(job: Job) -> None:
    """Each table's view as its candidates saw it, made again in this process (the same table and noise) where the
    run has not written it yet."""
    tables = TableGrasps(table_grasps_spec(job.scene))
    for table_id in range(job.settings.collect.tables):
        path = surface_path(job.run_dir, tables.name(table_id), "view")
        if not path.is_file():
            path.parent.mkdir(parents=True, exist_ok=True)
            save_view(tables.table_view(table_id), *WORLD, path)


def table_metrics(rows: pd.DataFrame) -> dict[str, float]:
    """What a collection on tables adds to its figures: its tables and objects, grasps that lifted two, and the
    neighbours pushed (mean of the farthest push per grasp, m)."""
    tried = rows[rows["target"].notna()] if "target" in rows else rows.iloc[:0]
    return {"tables": float(rows["grasp_id"].nunique()),
            "objects_placed": float(rows.groupby("grasp_id")["placed"].first().sum()),
            "two_lifted_rate": float((tried["lifted_count"] > 1).mean()) if len(tried) else float("nan"),
            "neighbour_push_mean": float(np.nanmean(tried["neighbour_push"])) if len(tried) else float("nan")}


def check_collection(scene: Scene) -> None:
    """collect.tables > 0: a table seen by a camera, drawn on by a view sampler, from a set large enough; geometry
    features read the table's view, there being no surface of a table."""
    check_tables(scene, "collect.tables", len(scene.library), "widen the object set")
    step = surface_step(scene.features)
    if step is not None and step.source != "view":
        raise ConfigError("features.source", step.source, "view for collect.tables: the features of a grasp on a "
                          "table read the table's view (a table has no surface file)")

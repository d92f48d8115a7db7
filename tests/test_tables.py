"""Grasps collected on tables of objects (collect.tables): each candidate drawn on the table's view, tried from the
table as it settled (its label the same as when tried first), recorded in the table's frame beside the view the job
writes; the same rows on any executor; a model trained on them plans declutter rounds."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import compose_config, tracking_overrides
from graspexp.execution.chunks import ChunkStore
from graspexp.execution.driver import Part, run_parts
from graspexp.execution.executors import LocalExecutor, ProcessExecutor
from graspexp.learn.geometry import Surface, load_surfaces
from graspexp.sim.tables import CANDIDATE_KEY, CENTRE, TableGrasps, table_task, tcp_of
from graspexp.stages import run
from graspexp.stages.scene import Scene
from graspexp.stages.settings import Settings
from graspexp.stages.tables import table_grasps_spec

TABLES = ["gripper=panda", "object=random_set", "object.split=train", "object.limit=12", "camera=side",
          "camera.width=160", "camera.height=120", "camera.fx=135", "camera.fy=135", "sampler=view_antipodal",
          "protocol.hold_duration=0.5", "scene=packed", "scene.objects=3", "features=geometry",
          "features.source=view"]


def tables_of(*overrides: str) -> TableGrasps:
    settings = Settings.from_config(compose_config([*TABLES, *overrides]))
    return table_grasps_spec(Scene(settings)).simulator()


def test_a_candidate_on_a_table_is_labelled_as_when_tried_first() -> None:
    """The third candidate's row, tried after two others on its table, is that of its trial on the table fresh; its
    pose is the TCP where it closed, in the table's (the world's) frame."""
    tables = tables_of("collect.num_grasps=3")
    rows = tables.run_table(0)
    assert [row["candidate"] for row in rows] == [0, 1, 2] and {row["object"] for row in rows} == {"packed_0000"}
    world = tables.built_table(0)
    try:
        drawn = tables.draw(tables.view(world, 0), tables.rng(0, CANDIDATE_KEY))(3)
        result = world.trial(drawn[2], CENTRE, world.nearest(tcp_of(drawn[2])[:3]), tables.spec.protocol)
    finally:
        world.close()
    assert (rows[2]["outcome"], rows[2]["object_lift"]) == (result.outcome.value, result.object_lift)
    assert rows[2]["target"] in rows[2]["objects"].split(",")
    for row, candidate in zip(rows, drawn):  # closed where planned, or short of it on the approach's axis (the guarded
        short = tcp_of(candidate)[:3] - [row["rel_x"], row["rel_y"], row["rel_z"]]  # approach stops at the ground)
        along = float(short @ np.asarray(candidate.direction))
        assert along > -1e-3 and np.linalg.norm(short - along * np.asarray(candidate.direction)) < 2e-3


@pytest.mark.slow
def test_a_collection_on_tables_is_the_same_on_any_executor(tmp_path: Path) -> None:
    spec = tables_of("collect.num_grasps=2").spec

    def rows_with(executor, name: str) -> pd.DataFrame:
        rows = run_parts([Part(spec, [0, 1, 2], ChunkStore(tmp_path / name, "tables"))], table_task, executor)[0]
        return rows[sorted(rows.columns)].sort_values(["grasp_id", "candidate"]).reset_index(drop=True)

    pd.testing.assert_frame_equal(rows_with(LocalExecutor(), "local"),
                                  rows_with(ProcessExecutor(workers=2, chunk_size=1), "pool"))


@pytest.mark.slow
def test_a_model_trained_on_tables_clears_tables(tmp_path: Path) -> None:
    """stage=clutter with collect.tables: the rows name their tables, whose views the job writes (the cloud the
    candidates were drawn on), the model trains on those views and plans the declutter rounds."""
    cfg = compose_config([*TABLES, "stage=clutter", "collect.tables=4", "collect.num_grasps=10",
                          "debug=small", "classifier.params.n_estimators=20",
                          "declutter.planners=[model]", "declutter.rounds=1", "declutter.candidates=4",
                          "declutter.objects={split: test}", "render.enabled=false", "executor.workers=1",
                          *tracking_overrides(tmp_path)])
    run(cfg, tmp_path / "run")
    rows = pd.read_parquet(tmp_path / "run" / "dataset.parquet")
    tables = sorted(rows["object"].unique())
    assert tables == [f"packed_{k:04d}" for k in range(4)] and len(rows) == 40
    assert rows["target"].notna().all() and (rows["placed"] >= 2).all()
    views = load_surfaces(tmp_path / "run", tables, "train.dataset", "view")
    again = tables_of("collect.num_grasps=10").table_view(1)
    np.testing.assert_array_equal(views["packed_0001"].points, again.points)
    assert isinstance(views["packed_0001"], Surface) and tuple(views["packed_0001"].up) == (0.0, 0.0, 1.0)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["collect/tables"] == 4 and metrics["collect/grasps"] == 40
    assert "train/roc_auc_mean" in metrics and metrics["declutter/model_grasps"] >= 1

"""Tables of several objects and the declutter benchmark: the same seed gives the same table and the same rounds in
any process; a grasp among neighbours ends the same whatever was tried on the table before it; a lifted object is
taken away and counted once; GSR and DR are what the rounds' rows say."""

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
from graspexp.sim.declutter import NO_GRASP, HighestPoint, RandomCandidate, Rounds, round_task
from graspexp.sim.tables import CENTRE, tcp_of
from graspexp.stages import run
from graspexp.stages.declutter import round_figures, rounds_spec
from graspexp.stages.scene import Scene
from graspexp.stages.settings import Settings
from graspexp.tracking.report import Row, render_markdown

SMALL_TABLE = ["gripper=panda", "object=random_set", "object.split=test", "camera=side", "camera.width=160",
               "camera.height=120", "camera.fx=135", "camera.fy=135", "sampler=view_antipodal",
               "protocol.hold_duration=0.5", "scene.objects=3"]


def rounds_of(scene: str, planner=None, *overrides: str) -> Rounds:
    built = Scene(Settings.from_config(compose_config([*SMALL_TABLE, f"scene={scene}", *overrides])))
    return rounds_spec(built, planner or RandomCandidate()).simulator()


def table_of(rounds: Rounds, round_id: int) -> list[tuple[str, tuple[float, ...]]]:
    world = rounds.built_table(round_id)
    try:
        return [(o.name, tuple(np.round(o.frame().position, 12))) for o in world.instances]
    finally:
        world.close()


@pytest.mark.parametrize("scene", ["packed", "pile"])
def test_the_same_seed_gives_the_same_table(scene: str) -> None:
    rounds = rounds_of(scene)
    first = table_of(rounds, 0)
    assert len(first) >= 2 and all(max(abs(p[0]), abs(p[1])) <= 0.15 and p[2] > 0.0 for _, p in first)
    assert table_of(rounds_of(scene), 0) == first  # another process's Rounds, the same table
    assert table_of(rounds, 1) != first
    assert table_of(rounds_of(scene, None, "seed=1"), 0) != first


def test_objects_are_drawn_at_scales_within_the_range() -> None:
    rounds = rounds_of("packed", None, "scene.scale_min=0.3", "scene.scale_max=0.45")
    scales = [entry["scale"] for entry in rounds.table.scaled(rounds.entries[:20], rounds.rng(0, 0))]
    assert all(0.3 <= s <= 0.45 for s in scales) and len(set(scales)) == 20
    assert [e["scale"] for e in rounds_of("packed").table.scaled(rounds.entries[:3], rounds.rng(0, 0))] == [0.5] * 3


def test_a_grasp_among_neighbours_ends_the_same_whatever_was_tried_before() -> None:
    """Each grasp starts from the frozen table restored, its contact caches emptied first: the second candidate's
    trial after the first's equals its trial on a table that saw none."""
    rounds = rounds_of("packed")
    spec = rounds.spec

    def candidates(world):
        view = rounds.camera.observe(world.client, CENTRE, world.bodies, rounds.rng(0, 1, 0))
        return rounds.draw(view, rounds.rng(0, 2, 0))(3)

    def trial(world, candidate):
        return world.trial(candidate, CENTRE, world.nearest(tcp_of(candidate)[:3]), spec.protocol)

    world = rounds.built_table(0)
    try:
        drawn = candidates(world)
        after = [trial(world, c) for c in drawn]  # each after the ones before it
    finally:
        world.close()
    for candidate, result in zip(drawn[1:], after[1:]):
        fresh = rounds.built_table(0)
        try:
            alone = trial(fresh, candidate)
        finally:
            fresh.close()
        assert alone == result
    assert len({r.outcome for r in after}) >= 1 and any(r.object_lift != 0.0 for r in after)


def test_the_table_unrendered_gives_the_same_view() -> None:
    rounds = rounds_of("pile")
    world = rounds.built_table(0)
    try:
        hidden = rounds.camera.observe(world.client, CENTRE, world.bodies, rounds.rng(0, 1, 0))
        world.client.changeVisualShape(world.plane, -1, rgbaColor=[1.0, 1.0, 1.0, 1.0])
        shown = rounds.camera.observe(world.client, CENTRE, world.bodies, rounds.rng(0, 1, 0))
    finally:
        world.close()
    assert len(shown.points) > 100
    np.testing.assert_array_equal(hidden.depth, shown.depth)
    np.testing.assert_array_equal(hidden.points, shown.points)


@pytest.fixture(scope="module")
def recorded() -> pd.DataFrame:
    rounds = rounds_of("packed", HighestPoint())
    return pd.DataFrame(round_task(rounds, [0, 1]))


def test_a_lifted_object_is_taken_away_and_counted_once(recorded: pd.DataFrame) -> None:
    for _, rows in recorded.groupby("grasp_id"):
        placed = rows["objects"].iloc[0].split(",")
        lifted = [name for names in rows.loc[rows["success"], "lifted"] for name in names.split(",") if name]
        assert len(lifted) == len(set(lifted)) and set(lifted) <= set(placed)
        for _, row in rows[rows["success"]].iterrows():  # never the target of a later grasp of its round
            later = rows[rows["attempt"] > row["attempt"]]
            assert not set(row["lifted"].split(",")) & set(later["target"])
        if rows["ended"].iloc[0] == "clear":
            assert sorted(lifted) == sorted(placed) or rows["pushed_out"].sum() > 0
    assert recorded["success"].any()


def test_gsr_and_dr_are_what_the_rows_say(recorded: pd.DataFrame) -> None:
    """By hand: every grasp tried and every object placed, from the rows of each round."""
    grasps = successes = placed = cleared = 0
    for _, rows in recorded.groupby("grasp_id"):
        placed += len(rows["objects"].iloc[0].split(","))
        tried = rows[rows["outcome"] != NO_GRASP]
        grasps += len(tried)
        successes += int(tried["success"].sum())
        cleared += sum(len(names.split(",")) for names in tried.loc[tried["success"], "lifted"])
    found = round_figures(recorded)
    assert found["grasps"] == grasps and found["objects"] == placed and found["rounds"] == 2
    assert found["gsr"] == successes / grasps and found["dr"] == cleared / placed


def test_the_report_shows_each_planner_on_tables() -> None:
    cleared = Row("panda", "random_set", "scene=pile", {"train/accuracy_mean": 0.8, "declutter/model_gsr": 0.75,
                                                       "declutter/model_dr": 0.8, "declutter/random_gsr": 0.5})
    text = render_markdown("report", [cleared], [], "report.png")
    assert "| panda | random_set | scene=pile | 0.750 | 0.800 | 0.500 | n/a | n/a | n/a |" in text
    assert "Model GSR" not in render_markdown("report", [Row("two", "duck", "", {"eval/accuracy": 0.9})], [], "r.png")


@pytest.mark.slow
def test_rounds_are_the_same_on_any_executor(tmp_path: Path) -> None:
    spec = rounds_of("pile").spec

    def rows_with(executor, name: str) -> pd.DataFrame:
        store = ChunkStore(tmp_path / name, "declutter")
        return run_parts([Part(spec, [0, 1, 2, 3], store)], round_task, executor)[0]

    local = rows_with(LocalExecutor(), "local")
    pool = rows_with(ProcessExecutor(workers=2, chunk_size=1), "pool")
    columns = sorted(local.columns)
    pd.testing.assert_frame_equal(local[columns].sort_values(["grasp_id", "attempt"]).reset_index(drop=True),
                                  pool[columns].sort_values(["grasp_id", "attempt"]).reset_index(drop=True))


@pytest.mark.slow
def test_the_stage_clears_tables_with_each_planner_and_logs_them(tmp_path: Path) -> None:
    cfg = compose_config([*SMALL_TABLE, "scene=packed", "stage=declutter", "declutter.planners=[random,highest]",
                          "declutter.rounds=2", "executor.workers=1", *tracking_overrides(tmp_path)])
    run(cfg, tmp_path / "run")
    table = pd.read_csv(tmp_path / "run" / "rounds.csv")
    assert sorted(table["planner"].unique()) == ["highest", "random"] and len(table) == 4
    assert (tmp_path / "run" / "declutter_first_grasps.png").stat().st_size > 0  # the first grasps replayed as stored
    assert (tmp_path / "run" / "declutter_round.gif").stat().st_size > 0
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    attempts = pd.read_csv(tmp_path / "run" / "declutter.csv", keep_default_na=False)
    for planner in ("random", "highest"):
        found = round_figures(attempts[attempts["planner"] == planner])
        assert metrics[f"declutter/{planner}_gsr"] == pytest.approx(found["gsr"], nan_ok=True)
        assert metrics[f"declutter/{planner}_dr"] == pytest.approx(found["dr"])

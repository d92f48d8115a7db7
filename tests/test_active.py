"""Active sampling: a collection's rounds simulate the candidates the classifier is least sure of."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import spec_of, train_settings
from graspexp.core.errors import ConfigError
from graspexp.dataset import QUATERNION_COLUMNS, usable_rows
from graspexp.learn.active import ActiveSampling, ChoosingModel
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.sim.simulator import COLLECT_STREAM, Simulator
from graspexp.stages import run

ACTIVE = ["stage=collect", "tracking.enabled=false", "collect.sampling=active", "collect.num_grasps=24",
          "active.initial=12", "active.batch=6", "active.candidates=4"]
SETTINGS = ActiveSampling(initial=12, batch=6, candidates=4)


def dataset(run_dir: Path) -> pd.DataFrame:
    return pd.read_parquet(run_dir / "dataset.parquet")


def expected_poses(cfg, ids: list[int]) -> pd.DataFrame:
    with Simulator(spec_of(cfg)) as simulator:
        return pd.DataFrame([simulator.expected_row(COLLECT_STREAM, i) for i in ids])


def test_rounds_simulate_the_candidates_the_model_of_the_grasps_so_far_is_least_sure_of(small_cfg,
                                                                                      tmp_path: Path) -> None:
    cfg = small_cfg(*ACTIVE)
    run(cfg, tmp_path / "run")
    df = dataset(tmp_path / "run")
    assert len(df) == 24 and df["grasp_id"].is_unique
    assert df["active_round"].value_counts().sort_index().tolist() == [12, 6, 6]
    assert set(df.loc[df["active_round"] == 0, "grasp_id"]) == set(range(12))
    for number in (1, 2):
        assert set(df.loc[df["active_round"] == number, "grasp_id"]) <= set(SETTINGS.pool(number))

    # Round 1: the model of the initial grasps, tuned by the grid, rates its picks nearest 0.5.
    tunable = CLASSIFIERS.build(cfg.classifier, features=FEATURES.build(cfg.features), seed=int(cfg.seed))
    model = ChoosingModel(tunable, train_settings(cfg), int(cfg.seed))(df[df["active_round"] == 0])
    pool = expected_poses(cfg, SETTINGS.pool(1))
    doubt = np.abs(model.predict_proba(pool)[:, 1] - 0.5)
    picked = pool["grasp_id"].isin(df.loc[df["active_round"] == 1, "grasp_id"]).to_numpy()
    assert picked.sum() == 6 and doubt[picked].max() <= doubt[~picked].min()


def test_expected_poses_are_where_unobstructed_trials_measure_the_grasp(small_cfg, tmp_path: Path) -> None:
    cfg = small_cfg("stage=collect", "tracking.enabled=false", "collect.num_grasps=24")
    run(cfg, tmp_path / "run")
    df = usable_rows(dataset(tmp_path / "run"))
    expected = expected_poses(cfg, df["grasp_id"].tolist())
    columns = ["rel_x", "rel_y", "rel_z"]
    gap = np.linalg.norm(expected[columns].to_numpy() - df[columns].to_numpy(), axis=1)
    turn = np.abs((expected[QUATERNION_COLUMNS].to_numpy() * df[QUATERNION_COLUMNS].to_numpy()).sum(axis=1))
    # The approach tracks its target to a fraction of a millimetre and stops where the hand meets the ground
    # (most of these side approaches do); only a finger brushing the object on the way in moves it further.
    assert np.mean(gap < 0.002) >= 0.8 and np.median(gap) < 0.001
    assert np.median(turn) > np.cos(np.radians(0.5) / 2)


@pytest.mark.slow
def test_an_active_dataset_is_the_same_for_any_worker_count_and_after_a_resume(small_cfg, tmp_path: Path) -> None:
    run(small_cfg(*ACTIVE, "executor.workers=2"), tmp_path / "two")
    run(small_cfg(*ACTIVE, "executor.workers=1"), tmp_path / "one")
    pd.testing.assert_frame_equal(dataset(tmp_path / "two"), dataset(tmp_path / "one"), check_exact=True)

    # Lose round 1's chunk: the rerun makes the same choices, simulates that chunk again and nothing else.
    chunks = {path: path.stat().st_mtime_ns for path in (tmp_path / "one" / "chunks" / "collect").glob("chunk_*")}
    first_round = set(dataset(tmp_path / "one").query("active_round == 1")["grasp_id"])
    lost = next(path for path in chunks if set(pd.read_parquet(path)["grasp_id"]) == first_round)
    lost.unlink()
    (tmp_path / "one" / "dataset.parquet").unlink()
    run(small_cfg(*ACTIVE, "executor.workers=1"), tmp_path / "one")
    assert {path: path.stat().st_mtime_ns for path in chunks if path != lost} == \
        {path: mtime for path, mtime in chunks.items() if path != lost} and lost.exists()
    pd.testing.assert_frame_equal(dataset(tmp_path / "one"), dataset(tmp_path / "two"), check_exact=True)


def test_a_larger_budget_adds_rounds_and_keeps_the_earlier_ones(small_cfg, tmp_path: Path) -> None:
    run(small_cfg(*ACTIVE, "collect.num_grasps=18"), tmp_path / "small")
    run(small_cfg(*ACTIVE), tmp_path / "large")
    small, large = dataset(tmp_path / "small"), dataset(tmp_path / "large")
    pd.testing.assert_frame_equal(small, large[large["active_round"] <= 1].reset_index(drop=True), check_exact=True)


def test_rounds_without_both_labels_take_the_next_candidates(small_cfg, tmp_path: Path, caplog) -> None:
    # A 50 kg cube: no grasp lifts it, so no model can be fitted and each round takes the pool in order.
    with caplog.at_level("WARNING", logger="graspexp"):
        run(small_cfg(*ACTIVE, "object.mass=50"), tmp_path / "run")
    df = dataset(tmp_path / "run")
    assert not df["success"].any()
    assert df.loc[df["active_round"] > 0, "grasp_id"].tolist() == SETTINGS.pool(1)[:6] + SETTINGS.pool(2)[:6]
    assert "too few grasps of one label" in caplog.text


@pytest.mark.parametrize("override, words", [
    ("collect.sampling=smart", ["collect.sampling", "smart", "random", "active"]),
    ("active.batch=0", ["active.batch", ">= 1"]),
    ("active.candidates=2.5", ["active.candidates", "2.5", "integer"]),
    ("+active.rounds=3", ["active.rounds", "batch", "candidates", "initial"]),
    ("active.initial=24", ["active.initial", "24", "fewer than collect.num_grasps (24)"]),
    ("train.target=robust", ["train.target", "robust", "collect.perturbations"]),
])
def test_bad_active_settings_fail_before_anything_runs(override: str, words: list[str], small_cfg,
                                                       tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as raised:
        run(small_cfg(*ACTIVE, override), tmp_path / "run")
    assert all(word in str(raised.value) for word in words), str(raised.value)
    assert not (tmp_path / "run" / "chunks").exists()

"""Labels you can trust: named outcomes, robustness scores, the shake and contact rules, the audit."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import compose_config, spec_of
from graspexp.core.geometry import quaternion_facing
from graspexp.dataset import GraspOutcome, usable_rows
from graspexp.sim.samplers import GraspCandidate
from graspexp.sim.simulator import Simulator
from graspexp.sim.trial import run_trial
from graspexp.stages import run
from graspexp.stages.audit import nudged_roc_auc


def top_down(roll: float) -> GraspCandidate:
    down = np.array([0.0, 0.0, -1.0])
    return GraspCandidate(tuple(down), quaternion_facing(down, roll), 0.15)


@pytest.fixture(scope="module")
def shaken() -> Simulator:
    # A 2 kg cube: the PR2's pads, friction-anchored, hold the 100 g one through any shake.
    cfg = compose_config(["gripper=two", "object=cube", "object.mass=2.0", "protocol=shake", "protocol.hold_duration=0.5"])
    with Simulator(spec_of(cfg)) as sim:
        yield sim


def test_shake_drops_a_grasp_that_holds_without_it(shaken: Simulator) -> None:
    calm = replace(shaken.spec.protocol, shake_duration=0.0)
    loose = top_down(roll=0.52)  # pads across the cube at an angle: holds still, not shaken
    assert run_trial(shaken.world, loose, calm).outcome is GraspOutcome.SUCCESS
    assert run_trial(shaken.world, loose, shaken.spec.protocol).outcome is GraspOutcome.DROPPED
    square = top_down(roll=0.0)  # pads flat on two faces: survives the shake
    assert run_trial(shaken.world, square, shaken.spec.protocol).outcome is GraspOutcome.SUCCESS


def test_min_contacts_turns_a_held_grasp_into_few_contacts(shaken: Simulator) -> None:
    protocol = replace(shaken.spec.protocol, shake_duration=0.0, min_contacts=3)  # the PR2 has two pads
    result = run_trial(shaken.world, top_down(0.0), protocol)
    assert result.outcome is GraspOutcome.FEW_CONTACTS and result.finger_contacts == 2


def test_every_row_has_outcome_contacts_and_hold_displacement(small_cfg, tmp_path: Path) -> None:
    run(small_cfg("stage=collect", "tracking.enabled=false"), tmp_path)
    df = pd.read_parquet(tmp_path / "dataset.parquet")
    assert set(df["outcome"]) <= {o.value for o in GraspOutcome}
    assert (df["success"] == (df["outcome"] == "success")).all()
    held = df[df["success"]]
    assert len(held) and (held["finger_contacts"] >= 1).all()
    assert held["hold_displacement"].between(0.0, 0.05).all()  # measured, and small for a held object
    never_held = df[df["outcome"].isin(["no_contact", "collision"])]
    assert never_held["hold_displacement"].isna().all()


def test_unstable_and_failed_rows_are_kept_but_not_trained_on() -> None:
    df = pd.DataFrame({"grasp_id": range(4), "outcome": ["success", "unstable", "failed", "dropped"]})
    assert usable_rows(df)["grasp_id"].tolist() == [0, 3]


def test_robustness_with_zero_noise_equals_the_nominal_label(small_cfg, tmp_path: Path) -> None:
    # Perturbing by nothing must reproduce the nominal trial exactly: robustness is then 0 or 1, equal to success.
    cfg = small_cfg("stage=collect", "tracking.enabled=false", "collect.num_grasps=6", "collect.perturbations=2",
                    "collect.perturb_position_std=0.0", "collect.perturb_rotation_std=0.0")
    run(cfg, tmp_path)
    df = pd.read_parquet(tmp_path / "dataset.parquet")
    assert (df["robustness"] == df["success"].astype(float)).all()


def test_robustness_scores_are_fractions_of_perturbed_trials(small_cfg, tmp_path: Path) -> None:
    cfg = small_cfg("stage=collect", "collect.num_grasps=6", "collect.perturbations=4",
                    "collect.perturb_position_std=0.01", "collect.perturb_rotation_std=0.2")
    metrics = run(cfg, tmp_path)
    robustness = pd.read_parquet(tmp_path / "dataset.parquet")["robustness"]
    assert robustness.between(0.0, 1.0).all() and np.allclose((robustness * 4) % 1, 0)
    assert 0.0 < robustness.mean() < 1.0  # large nudges change some outcomes, not all
    assert metrics["collect/robustness_mean"] == pytest.approx(robustness.mean())


def test_training_on_the_robust_label(small_cfg, tmp_path: Path) -> None:
    cfg = small_cfg("collect.num_grasps=16", "collect.perturbations=2", "collect.perturb_position_std=0.002",
                    "train.target=robust", "train.robust_threshold=0.5", "evaluate.num_grasps=4", "tracking.enabled=false")
    metrics = run(cfg, tmp_path)
    evaluation = pd.read_parquet(tmp_path / "evaluation.parquet")
    assert (evaluation["label"] == (evaluation["robustness"] >= 0.5)).all()
    assert "train/accuracy_mean" in metrics


@pytest.mark.slow
def test_audit_reexecutes_grasps_identically_in_fresh_processes(small_cfg, tmp_path: Path) -> None:
    run(small_cfg("stage=collect", "tracking.enabled=false", "collect.num_grasps=6"), tmp_path / "data")
    dataset = tmp_path / "data" / "dataset.parquet"
    audit = ["stage=audit", f"audit.dataset={dataset}", "audit.grasps=4", "audit.perturbations=1"]
    metrics = run(small_cfg(*audit), tmp_path / "audit")
    assert metrics["audit/grasps"] == 4
    assert metrics["audit/agreement"] == 1.0 and metrics["audit/pose_identical"] == 1.0
    assert 0.0 <= metrics["audit/flip_rate_1mm"] <= 1.0 and "audit/flip_rate_0.01mm" in metrics
    assert 0.0 <= metrics["audit/unstable_rate_1mm"] <= 1.0  # nudged runs with no label, not flips
    assert "audit/nudged_roc_auc_1mm" in metrics and "audit/nudged_roc_auc_0.01mm" in metrics
    # The audit can fail: with another seed the same ids are other grasps, and final poses differ.
    other = run(small_cfg(*audit, "seed=5", "tracking.enabled=false"), tmp_path / "other")
    assert other["audit/pose_identical"] < 1.0


def test_nudged_roc_auc_scores_each_grasp_by_its_nudged_success_share() -> None:
    # Shares: 1 and 1/3 for the successes, 1/3 for the judged failure (1 of 3 nudges succeeded); the
    # failure with no judged run is left out. Pairs: (1 > 1/3) counts 1, the tie 1/3 = 1/3 a half.
    table = pd.DataFrame({"label": [True, True, False, False], "judged_1mm": [3, 3, 3, 0],
                          "flips_1mm": [0, 2, 1, 0]})
    assert nudged_roc_auc(table, "1mm") == pytest.approx(0.75)
    assert math.isnan(nudged_roc_auc(table[table["label"]], "1mm"))


def test_audit_refuses_a_dataset_of_another_combination(small_cfg, tmp_path: Path) -> None:
    run(small_cfg("stage=collect", "tracking.enabled=false", "collect.num_grasps=2"), tmp_path / "data")
    from graspexp.core.errors import ConfigError

    with pytest.raises(ConfigError, match="audit.dataset"):
        run(small_cfg("stage=audit", f"audit.dataset={tmp_path / 'data' / 'dataset.parquet'}", "object=duck",
                      "tracking.enabled=false"), tmp_path / "audit", chosen={"object"})  # as run.py says it

"""Shared test helpers: real Hydra composition of the shipped config, made small."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"

# Small but real: few grasps, a short hold, a one-point grid with few trees, one process (the tests of
# parallel work ask for workers themselves). Side approaches down to 75 degrees from the vertical and 0.3 rad
# of orientation noise make failures common enough that a handful of grasps holds both labels for every
# gripper and object (the seed settings give the PR2 3 failures in its first 32 duck grasps).
SMALL = [
    "gripper=two",
    "object=cube",
    "collect.num_grasps=16",
    "sampler.polar_max_deg=75",
    "sampler.orientation_noise=0.3",
    "collect.progress=false",
    "evaluate.num_grasps=6",
    "protocol.hold_duration=0.5",
    "train.splits=2",
    "train.cv_folds=2",
    "classifier.grid=[{n_estimators:[10]}]",
    "collect.workers=1",
    "train.n_jobs=1",
]


def compose_config(overrides: list[str] = ()) -> DictConfig:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def tracking_overrides(tmp_path: Path) -> list[str]:
    return [f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", f"tracking.artifact_root={tmp_path}/artifacts"]


def options(group: str) -> list[str]:
    return sorted(path.stem for path in (CONF / group).glob("*.yaml"))


@pytest.fixture
def small_cfg(tmp_path: Path):
    """Compose the shipped config, shrunk, with MLflow in a temp SQLite store."""

    def make(*overrides: str) -> DictConfig:
        return compose_config([*SMALL, *tracking_overrides(tmp_path), *overrides])

    return make

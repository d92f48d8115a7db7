"""Shared test helpers: real Hydra composition of the shipped config, made small."""

from __future__ import annotations

import atexit
import functools
import shutil
import signal
import tempfile
from collections.abc import Sequence
from pathlib import Path

import pytest
from omegaconf import DictConfig

from graspexp.config import compose
from graspexp.learn.training import TrainSettings
from graspexp.sim.simulator import SceneSpec
from graspexp.stages.checks import check
from graspexp.stages.scene import Scene
from graspexp.stages.settings import Settings
from graspexp.stages.stage import stage_named

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"

# Small but real: debug=small (the wide hemisphere, whose common failures give a handful of grasps both labels for
# every gripper and object; a short hold, two folds, one process; the tests of parallel work ask for workers
# themselves), 16 grasps and 6 fresh ones, a one-point grid with few trees, no pictures (the tests of pictures
# turn them on: re-executing and rendering grasps costs a small job about as much as the rest of its stages).
SMALL = [
    "debug=small",
    "sampler=hemisphere_wide",
    "gripper=two",
    "object=cube",
    "collect.num_grasps=16",
    "evaluate.num_grasps=6",
    "classifier.grid=[{n_estimators:[10]}]",
    "render.enabled=false",
]


def compose_config(overrides: Sequence[str] = ()) -> DictConfig:
    return compose(overrides, CONF)


def spec_of(cfg: DictConfig) -> SceneSpec:
    """The scene a job of `cfg` simulates."""
    return Scene(Settings.from_config(cfg)).spec


def train_settings(cfg: DictConfig) -> TrainSettings:
    return Settings.from_config(cfg).train


def validate(cfg: DictConfig, run_dir: Path, stages: Sequence[str]) -> None:
    """Every check run() makes before a job of `stages` starts."""
    check(Scene(Settings.from_config(cfg)), run_dir, [stage_named(name) for name in stages])


def answers_ctrl_c() -> None:
    """A Popen preexec_fn: the child answers SIGINT as from a terminal even when the suite itself was started in
    the background, where the shell ignores SIGINT and every child would inherit that."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def children(pid: int) -> list[int]:
    """The processes whose parent is `pid` (a job's pool workers), from /proc."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # gone meanwhile
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def alive(pid: int) -> bool:
    """The process runs (a zombie, ended but not yet reaped, does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def is_pool_worker(pid: int) -> bool:
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    return b"spawn_main" in cmdline


@functools.cache
def empty_store() -> Path:
    """An MLflow SQLite store as MLflow makes it before its first run (its tables created and migrated: 1.2-2.5 s a
    store), made once per test process in a folder of its own and removed at exit; each test gets a copy."""
    import mlflow

    folder = Path(tempfile.mkdtemp(prefix="graspexp-empty-store-"))
    atexit.register(shutil.rmtree, folder, True)
    mlflow.MlflowClient(f"sqlite:///{folder}/mlflow.db").search_experiments()
    return folder / "mlflow.db"


def tracking_overrides(tmp_path: Path) -> list[str]:
    """MLflow in a real SQLite store in `tmp_path`: a copy of the empty store where the test has none yet (a test that
    a mistake opens no store removes it first)."""
    store = tmp_path / "mlflow.db"
    if not store.exists():
        tmp_path.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(empty_store(), store)
    return [f"tracking.uri=sqlite:///{store}", f"tracking.artifact_root={tmp_path}/artifacts"]


def options(group: str) -> list[str]:
    return sorted(path.stem for path in (CONF / group).glob("*.yaml"))


@pytest.fixture
def small_cfg(tmp_path: Path):
    """Compose the shipped config, shrunk, with MLflow in a temp SQLite store."""

    def make(*overrides: str) -> DictConfig:
        return compose_config([*SMALL, *tracking_overrides(tmp_path), *overrides])

    return make

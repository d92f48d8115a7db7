"""run.py as a user runs it: Hydra composition from the command line, errors as one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mlflow
import pytest

from conftest import ROOT, SMALL, tracking_overrides

pytestmark = pytest.mark.slow  # processes of their own: run.py jobs, sweeps, servers, docs generated


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "run.py", *args], cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_run_py_runs_all_stages_logs_the_hydra_config_and_shows_none_of_pybullet_s_console_lines(tmp_path: Path) \
        -> None:
    # PyBullet's C code prints its build time on import and argv[0]= on each connect, in the job's process and in
    # every worker's; graspexp.sim.engine keeps them out, and the job's own lines stay.
    done = run_cli(*SMALL, "executor.workers=2", *tracking_overrides(tmp_path), f"hydra.run.dir={tmp_path / 'run'}")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "run" / "dataset.parquet").is_file() and (tmp_path / "run" / ".hydra" / "config.yaml").is_file()
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    (run_id,) = mlflow.search_runs(experiment_names=["graspexp"])["run_id"]
    logged = {a.path for a in mlflow.MlflowClient().list_artifacts(run_id, "hydra")}
    assert {"hydra/config.yaml", "hydra/overrides.yaml"} <= logged
    for noise in ("pybullet build time", "argv[0]="):
        assert noise not in done.stdout and noise not in done.stderr, noise
    assert "collected 16 grasps" in done.stdout + done.stderr


def test_unknown_option_lists_the_available_ones(tmp_path: Path) -> None:
    done = run_cli("gripper=four", f"hydra.run.dir={tmp_path}")
    assert done.returncode != 0
    assert "gripper/four" in done.stderr and "three" in done.stderr and "two" in done.stderr


def test_unknown_type_is_one_line_without_traceback(tmp_path: Path) -> None:
    done = run_cli("gripper.type=four_finger", "tracking.enabled=false", f"hydra.run.dir={tmp_path}")
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    (line,) = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert "gripper.type" in line and "four_finger" in line and "urdf_gripper" in line


def test_a_tracking_uri_mlflow_cannot_open_is_one_line_without_traceback(tmp_path: Path) -> None:
    done = run_cli(*SMALL, "tracking.uri=ftp://example.invalid/x", f"hydra.run.dir={tmp_path}")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    (line,) = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert line.startswith("error: tracking.uri='ftp://example.invalid/x' is not valid: expected sqlite:///")
    assert not (tmp_path / "chunks").exists()

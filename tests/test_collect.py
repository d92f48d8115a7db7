"""Parallel, crash-safe, resumable collection, driven through real processes and real signals."""

from __future__ import annotations

import dataclasses
import signal
import subprocess
import sys
import time
from pathlib import Path

import joblib
import mlflow
import pandas as pd
import pytest

from conftest import ROOT, alive, answers_ctrl_c, children, compose_config, is_pool_worker, spec_of, tracking_overrides
from dying_worker import die
from graspexp.core.errors import ConfigError, WorkerFault
from graspexp.execution.chunks import ChunkStore
from graspexp.execution.driver import run_chunked, simulate_grasps
from graspexp.execution.executors import ProcessExecutor
from graspexp.sim.simulator import COLLECT_STREAM
from graspexp.stages import run

COLLECT = ["stage=collect", "gripper=two", "object=cube", "collect.num_grasps=60", "collect.progress=false",
           "protocol.hold_duration=0.5"]


def start(run_dir: Path, *overrides: str) -> subprocess.Popen:
    args = [sys.executable, "run.py", *COLLECT, f"hydra.run.dir={run_dir}", *overrides]
    return subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=answers_ctrl_c)


def wait_for_chunks(run_dir: Path, count: int, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while len(list((run_dir / "chunks" / "collect").glob("chunk_*.parquet"))) < count:
        assert time.monotonic() < deadline, "no chunks were written"
        time.sleep(0.05)


def dataset(run_dir: Path) -> pd.DataFrame:
    return pd.read_parquet(run_dir / "dataset.parquet")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    """The dataset of the processes' own config, collected in one go by this process (once for the tests that
    interrupt it three ways)."""
    whole = tmp_path_factory.mktemp("whole")
    run(compose_config([*COLLECT, "tracking.enabled=false", "executor.workers=1"]), whole)
    return dataset(whole)


@pytest.mark.slow
def test_two_workers_give_the_same_dataset_as_one(small_cfg, tmp_path: Path) -> None:
    run(small_cfg("stage=collect", "tracking.enabled=false", "collect.num_grasps=24", "executor.workers=2"),
        tmp_path / "two")
    run(small_cfg("stage=collect", "tracking.enabled=false", "collect.num_grasps=24", "executor.workers=1"),
        tmp_path / "one")
    pd.testing.assert_frame_equal(dataset(tmp_path / "two"), dataset(tmp_path / "one"), check_exact=True)


@pytest.mark.slow
def test_sigkill_then_rerun_completes_with_the_same_rows(tmp_path: Path, uninterrupted: pd.DataFrame) -> None:
    run_dir = tmp_path / "killed"
    process = start(run_dir, "tracking.enabled=false")
    wait_for_chunks(run_dir, 2)
    workers = children(process.pid)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)
    kept = len(list((run_dir / "chunks" / "collect").glob("chunk_*.parquet")))
    assert 2 <= kept < 6 and not (run_dir / "dataset.parquet").exists()
    deadline = time.monotonic() + 15
    while any(map(alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert workers and not any(map(alive, workers))  # orphaned workers end themselves

    again = start(run_dir, "tracking.enabled=false")
    out, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert "resuming" in out
    pd.testing.assert_frame_equal(dataset(run_dir), uninterrupted, check_exact=True)


@pytest.mark.slow
def test_ctrl_c_keeps_chunks_marks_the_run_killed_and_resume_finishes(tmp_path: Path,
                                                                     uninterrupted: pd.DataFrame) -> None:
    outputs = tmp_path / "outputs"
    process = start(outputs / "runs" / "first", f"paths.outputs={outputs}", *tracking_overrides(tmp_path))
    wait_for_chunks(outputs / "runs" / "first", 2)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130
    assert "collect.resume=true" in err and "Traceback" not in err
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    assert mlflow.search_runs(experiment_names=["graspexp"])["status"].tolist() == ["KILLED"]

    # The same command with collect.resume=true, in a new run directory, picks up the finished chunks.
    resumed = start(outputs / "runs" / "second", f"paths.outputs={outputs}", "collect.resume=true",
                    "tracking.enabled=false")
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    assert "finished collect chunks taken from" in out
    pd.testing.assert_frame_equal(dataset(outputs / "runs" / "second"), uninterrupted,
                                  check_exact=True)


@pytest.mark.slow
def test_a_worker_killed_mid_run_is_replaced_and_its_grasps_retried(tmp_path: Path,
                                                                   uninterrupted: pd.DataFrame) -> None:
    run_dir = tmp_path / "workers"
    process = start(run_dir, "tracking.enabled=false", "executor.workers=2")
    wait_for_chunks(run_dir, 1)
    workers = [pid for pid in children(process.pid) if is_pool_worker(pid)]
    assert workers, "no pool worker found"
    subprocess.run(["kill", "-9", str(workers[0])], check=True)
    out, err = process.communicate(timeout=300)
    assert process.returncode == 0, err
    assert "a worker died; retrying" in out
    pd.testing.assert_frame_equal(dataset(run_dir), uninterrupted, check_exact=True)


@pytest.mark.slow
def test_evaluation_resumes_the_fresh_grasps_of_an_earlier_run(small_cfg, tmp_path: Path, caplog) -> None:
    # Comparing classifiers on one dataset: the second run adopts both the collection and the fresh grasps.
    outputs = tmp_path / "outputs"
    common = ("tracking.enabled=false", f"paths.outputs={outputs}", "collect.resume=true")
    run(small_cfg(*common), outputs / "runs" / "forest")
    with caplog.at_level("INFO", logger="graspexp"):
        run(small_cfg(*common, "classifier=logistic_regression", "classifier.grid=[{}]"), outputs / "runs" / "logistic")
    assert "finished collect chunks taken from" in caplog.text
    assert "finished evaluate chunks taken from" in caplog.text and "resuming: 6 of 6 grasps" in caplog.text
    fresh = [pd.read_parquet(outputs / "runs" / name / "evaluation.parquet") for name in ("forest", "logistic")]
    pd.testing.assert_series_equal(fresh[0]["outcome"], fresh[1]["outcome"])


def test_resuming_from_a_run_of_another_config_is_refused(small_cfg, tmp_path: Path) -> None:
    run(small_cfg(*COLLECT, "tracking.enabled=false", "collect.num_grasps=10"), tmp_path / "first")
    other = small_cfg(*COLLECT, "tracking.enabled=false", "protocol.hold_duration=0.4",
                      f"collect.resume={tmp_path / 'first'}")
    with pytest.raises(ConfigError, match=r"(?s)collect.resume=.*first.*with this config.*another config"):
        run(other, tmp_path / "second")
    assert not list((tmp_path / "second" / "chunks" / "collect").glob("chunk_*.parquet"))


@pytest.mark.slow
def test_a_pool_started_inside_a_joblib_worker_runs_every_grasp(small_cfg, tmp_path: Path) -> None:
    """A joblib (loky) worker's start method is `loky`, which the fresh interpreters of its own pool do not know."""
    spec, ids = spec_of(small_cfg()), list(range(12))
    (inside,) = joblib.Parallel(n_jobs=2)(joblib.delayed(simulate_grasps)(
        spec, ids, COLLECT_STREAM, ChunkStore(tmp_path / "inside", "f"), ProcessExecutor(workers=2)) for _ in range(1))
    alone = simulate_grasps(spec, ids, COLLECT_STREAM, ChunkStore(tmp_path / "alone", "f"))
    assert "failed" not in set(inside["outcome"])
    pd.testing.assert_frame_equal(inside, alone, check_exact=True)


@pytest.mark.slow
def test_workers_that_cannot_start_are_a_worker_fault_not_failed_grasps(small_cfg, tmp_path: Path) -> None:
    spec = spec_of(small_cfg())
    broken = dataclasses.replace(spec, gripper={**spec.gripper, "urdf": str(tmp_path / "gone.urdf")})
    store = ChunkStore(tmp_path / "chunks", "f")
    with pytest.raises(WorkerFault, match="could not start.*executor.workers=1"):
        simulate_grasps(broken, list(range(30)), COLLECT_STREAM, store, ProcessExecutor(workers=2))
    assert store.files() == []  # no grasp is recorded `failed` for a pool that never ran one


@pytest.mark.slow
def test_workers_that_keep_dying_are_a_worker_fault_and_a_resume_runs_their_grasps(small_cfg, tmp_path: Path) -> None:
    spec, ids, store = spec_of(small_cfg()), list(range(20)), ChunkStore(tmp_path / "chunks", "f")
    with pytest.raises(WorkerFault, match="20 of 20 grasps could not be run"):
        run_chunked(spec, die, ids, store, ProcessExecutor(workers=2))
    assert len(store.files()) == 2  # recorded `failed`, for the record
    resumed = simulate_grasps(spec, ids, COLLECT_STREAM, store)
    alone = simulate_grasps(spec, ids, COLLECT_STREAM, ChunkStore(tmp_path / "alone", "f"))
    pd.testing.assert_frame_equal(resumed, alone, check_exact=True)


@pytest.mark.slow
def test_a_collection_whose_workers_keep_being_killed_is_a_failed_job(tmp_path: Path) -> None:
    """Not a FINISHED run of `failed` rows: exit status 71, one line saying how to resume, the MLflow run FAILED."""
    run_dir = tmp_path / "run"
    process = start(run_dir, "executor.workers=2", "collect.num_grasps=20", *tracking_overrides(tmp_path))
    while process.poll() is None:
        for pid in children(process.pid):
            if is_pool_worker(pid):
                subprocess.run(["kill", "-9", str(pid)], check=False)
        time.sleep(0.02)
    _, err = process.communicate()
    assert process.returncode == WorkerFault.exit_status, err
    assert "Traceback" not in err
    (line,) = [text for text in err.splitlines() if text.startswith("error:")]
    assert f"{run_dir}/chunks" in line and "collect.resume=true" in line
    assert not (run_dir / "dataset.parquet").exists()
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    assert mlflow.search_runs(experiment_names=["graspexp"])["status"].tolist() == ["FAILED"]


def test_a_run_ends_saying_where_its_files_and_its_mlflow_run_are(small_cfg, tmp_path: Path, caplog) -> None:
    with caplog.at_level("INFO", logger="graspexp"):
        run(small_cfg(*COLLECT, "collect.num_grasps=10", *tracking_overrides(tmp_path)), tmp_path / "run")
    last = caplog.records[-1].getMessage()
    said = f"done: this run's files are in {tmp_path / 'run'} (MLflow run "
    assert last.startswith(said) and last.endswith(f" at sqlite:///{tmp_path}/mlflow.db)"), last
    run_id = last.removeprefix(said).split()[0]
    assert mlflow.MlflowClient(f"sqlite:///{tmp_path}/mlflow.db").get_run(run_id).info.status == "FINISHED"

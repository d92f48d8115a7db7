"""Tracking against a real `mlflow server` (SQLite backend, artifacts served by it) on 127.0.0.1, against one that
dies mid-run, and against none."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import mlflow
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from conftest import CONF, ROOT, tracking_overrides
from graspexp.core.errors import ConfigError, TrackingFault
from graspexp.execution.executors import ExecutorParameters
from graspexp.stages import run
from graspexp.tracking.sweep import PARENT_FILE, MlflowSweep

pytestmark = pytest.mark.slow  # processes of their own: run.py jobs, sweeps, servers, docs generated

START_TIMEOUT = 120.0  # s; the first start creates the database, on a busy 2-core machine that takes a while
CHUNKS_TIMEOUT = 60.0  # s for run.py to start and finish two chunks
EXIT_TIMEOUT = 30.0  # s from losing the server to run.py's exit: a few requests of at most 5 s each, no retries
RESUME_TIMEOUT = 120.0  # s for a rerun to simulate the rest


@dataclass(frozen=True)
class Server:
    uri: str
    artifacts: Path
    process: subprocess.Popen  # leads its own session: the server and the uvicorn worker it forks


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until_up(uri: str, process: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + START_TIMEOUT
    while time.monotonic() < deadline:
        if process.poll() is not None:
            pytest.fail(f"mlflow server exited with {process.returncode}:\n{log.read_text()[-3000:]}")
        try:
            urllib.request.urlopen(f"{uri}/health", timeout=1).close()
            return
        except OSError:
            time.sleep(0.25)
    pytest.fail(f"mlflow server not up after {START_TIMEOUT:.0f} s:\n{log.read_text()[-3000:]}")


def stop(process: subprocess.Popen, sig: signal.Signals = signal.SIGTERM) -> None:
    """Signal the server's whole process group, so its worker goes too, and reap it (SIGKILL if it lingers)."""
    os.killpg(process.pid, sig)
    try:
        process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()


@contextmanager
def serve(root: Path) -> Iterator[Server]:
    """A real `mlflow server` with its SQLite store and artifacts under `root`, stopped on exit."""
    uri, log = f"http://127.0.0.1:{free_port()}", root / "server.log"
    command = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", f"sqlite:///{root}/mlflow.db",
               "--artifacts-destination", str(root / "artifacts"), "--host", "127.0.0.1",
               "--port", uri.rsplit(":", 1)[1], "--workers", "1"]
    env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}  # tracking only: no GenAI job runner
    with log.open("w") as out:
        process = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    try:
        wait_until_up(uri, process, log)
        yield Server(uri, root / "artifacts", process)
    finally:
        if process.poll() is None:  # a test may have stopped it already
            stop(process)


@pytest.fixture(scope="module")
def mlflow_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    with serve(tmp_path_factory.mktemp("server")) as server:
        yield server


def test_a_job_logs_over_http_and_reads_back(mlflow_server: Server, small_cfg, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    metrics = run(small_cfg(f"tracking.uri={mlflow_server.uri}"), run_dir)

    client = mlflow.MlflowClient(mlflow_server.uri)
    experiment = client.get_experiment_by_name("graspexp")
    assert experiment.artifact_location.startswith("mlflow-artifacts:")  # the server decides, not our artifact_root
    (logged,) = client.search_runs([experiment.experiment_id])
    assert logged.info.status == "FINISHED" and logged.data.params["collect.num_grasps"] == "16"
    assert logged.data.metrics["eval/accuracy"] == pytest.approx(metrics["eval/accuracy"])
    # Artifacts go up through the server into its --artifacts-destination and come back unchanged.
    path = client.download_artifacts(logged.info.run_id, "dataset/dataset.parquet", str(tmp_path))
    pd.testing.assert_frame_equal(pd.read_parquet(path), pd.read_parquet(run_dir / "dataset.parquet"))
    assert len(list(mlflow_server.artifacts.rglob("dataset.parquet"))) == 1
    (model,) = client.search_logged_models([experiment.experiment_id])
    local = mlflow.artifacts.download_artifacts(artifact_uri=model.artifact_location, dst_path=str(tmp_path / "model"),
                                                tracking_uri=mlflow_server.uri)
    dataset = pd.read_parquet(run_dir / "dataset.parquet")
    assert len(mlflow.sklearn.load_model(local).predict(dataset)) == len(dataset)


def test_unreachable_server_is_one_error_naming_it_before_collection(small_cfg, tmp_path: Path) -> None:
    uri = f"http://127.0.0.1:{free_port()}"  # nothing listens there
    started = time.monotonic()
    with pytest.raises(ConfigError) as error:
        run(small_cfg(f"tracking.uri={uri}"), tmp_path / "run")
    assert time.monotonic() - started < 30  # not MLflow's minutes of retries
    message = str(error.value)
    assert "tracking.uri" in message and uri in message and "\n" not in message
    assert not (tmp_path / "run" / "dataset.parquet").exists() and not (tmp_path / "run" / "chunks").exists()


def test_sweep_against_unreachable_server_stops_before_any_job(tmp_path: Path, capsys) -> None:
    uri = f"http://127.0.0.1:{free_port()}"
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        overrides = [*tracking_overrides(tmp_path), f"tracking.uri={uri}", f"hydra.sweep.dir={tmp_path / 's'}"]
        cfg = compose(config_name="config", overrides=overrides, return_hydra_config=True)
    with pytest.raises(SystemExit) as stopped:
        MlflowSweep().on_multirun_start(config=cfg)
    assert stopped.value.code == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("error: tracking.uri=") and uri in line
    assert not (tmp_path / "s" / PARENT_FILE).exists()


def test_a_sweep_whose_server_is_gone_when_it_ends_exits_saying_how_to_resume(tmp_path: Path, capsys,
                                                                              monkeypatch) -> None:
    """Hydra turns a callback's exception into a warning: the sweep would exit 0 whatever its jobs did."""
    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    (tmp_path / "server").mkdir()
    with serve(tmp_path / "server") as server:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            overrides = [f"tracking.uri={server.uri}", f"hydra.sweep.dir={tmp_path / 's'}"]
            cfg = compose(config_name="config", overrides=overrides, return_hydra_config=True)
        sweep = MlflowSweep()
        sweep.on_multirun_start(config=cfg)
        stop(server.process)
        with pytest.raises(SystemExit) as stopped:
            sweep.on_multirun_end(config=cfg)
    assert stopped.value.code == TrackingFault.exit_status
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"error: lost the tracking server at {server.uri} (")
    assert sweep.parent_run_id in line and "collect.resume=true" in line


def test_a_run_that_loses_its_server_keeps_every_finished_grasp(tmp_path: Path) -> None:
    """A tracking server that dies mid-collection costs no finished trial, and the user gets one line, not a
    traceback, that says where the grasps are and how to go on."""
    run_dir = tmp_path / "run"
    chunk_dir = run_dir / "chunks" / "collect"
    command = [sys.executable, "run.py", "stage=collect", "gripper=two", "object=cube", "collect.num_grasps=60",
               "protocol.hold_duration=0.5", "collect.progress=false", f"hydra.run.dir={run_dir}"]
    # MLflow's defaults (7 retries with backoff, 120 s per request) would keep a lost run going for minutes.
    env = {**os.environ, "MLFLOW_HTTP_REQUEST_MAX_RETRIES": "0", "MLFLOW_HTTP_REQUEST_TIMEOUT": "5",
           "HYDRA_FULL_ERROR": "0"}
    (tmp_path / "server").mkdir()
    with serve(tmp_path / "server") as server:
        job = subprocess.Popen([*command, f"tracking.uri={server.uri}"], cwd=ROOT, env=env, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            deadline = time.monotonic() + CHUNKS_TIMEOUT
            while len(list(chunk_dir.glob("chunk_*.parquet"))) < 2:
                assert job.poll() is None, f"run.py ended before two chunks:\n{job.stderr.read()}"
                assert time.monotonic() < deadline, f"fewer than two chunks after {CHUNKS_TIMEOUT:.0f} s"
                time.sleep(0.05)
            stop(server.process, signal.SIGKILL)  # as a crashed server host: no goodbye to the client
            try:
                out, err = job.communicate(timeout=EXIT_TIMEOUT)
            except subprocess.TimeoutExpired:
                pytest.fail(f"run.py still running {EXIT_TIMEOUT:.0f} s after its tracking server went away")
        finally:
            if job.poll() is None:
                job.kill()
                job.wait()

    assert job.returncode == TrackingFault.exit_status, err  # a fault of the run, not of its config
    assert "Traceback" not in err
    (line,) = [text for text in err.splitlines() if text.startswith("error:")]
    assert line.startswith(f"error: lost the tracking server at {server.uri} (")
    assert f"{run_dir}/chunks" in line and "collect.resume=true" in line

    # Every chunk is whole (no temp file left), the ids distinct and a contiguous prefix of whole chunks.
    assert not list(chunk_dir.glob(".*partial*"))
    chunks = [pd.read_parquet(path) for path in sorted(chunk_dir.glob("chunk_*.parquet"))]
    ids = [int(i) for chunk in chunks for i in chunk["grasp_id"]]
    assert len(chunks) >= 2 and all(len(chunk) == ExecutorParameters().chunk_size for chunk in chunks)
    assert ids == list(range(len(ids)))

    if not (run_dir / "dataset.parquet").exists():  # the server went away before the dataset was written
        again = subprocess.run([*command, "tracking.enabled=false"], cwd=ROOT, capture_output=True, text=True,
                               timeout=RESUME_TIMEOUT)
        assert again.returncode == 0, again.stderr
        assert "resuming" in again.stdout
    dataset = pd.read_parquet(run_dir / "dataset.parquet")
    assert dataset["grasp_id"].tolist() == list(range(60))
    pd.testing.assert_frame_equal(dataset.head(len(ids)), pd.concat(chunks, ignore_index=True), check_exact=True)

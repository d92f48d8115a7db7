"""Tracking against a real `mlflow server` (SQLite backend, artifacts served by it) on 127.0.0.1, and against none."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import mlflow
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from conftest import CONF, tracking_overrides
from graspexp.errors import ConfigError
from graspexp.pipeline import run
from graspexp.sweep import PARENT_FILE, MlflowSweep

START_TIMEOUT = 120.0  # s; the first start creates the database, on a busy 2-core machine that takes a while


@dataclass(frozen=True)
class Server:
    uri: str
    artifacts: Path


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


@pytest.fixture(scope="module")
def mlflow_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    root = tmp_path_factory.mktemp("server")
    uri, log = f"http://127.0.0.1:{free_port()}", root / "server.log"
    command = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", f"sqlite:///{root}/mlflow.db",
               "--artifacts-destination", str(root / "artifacts"), "--host", "127.0.0.1",
               "--port", uri.rsplit(":", 1)[1], "--workers", "1"]
    env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}  # tracking only: no GenAI job runner
    with log.open("w") as out:
        process = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    try:
        wait_until_up(uri, process, log)
        yield Server(uri, root / "artifacts")
    finally:
        os.killpg(process.pid, signal.SIGTERM)  # its own session: the server and its uvicorn worker
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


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

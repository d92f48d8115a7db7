"""The three stages end to end, on real PyBullet, scikit-learn and an MLflow SQLite store."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import mlflow
import pandas as pd
import pytest

from conftest import ROOT, SMALL, alive, answers_ctrl_c, children, is_pool_worker, tracking_overrides
from graspexp.core.errors import ConfigError
from graspexp.dataset import POSE_COLUMNS
from graspexp.stages import run
from graspexp.tracking.tracker import Tracker

PICTURES = ("grasps_eval.png", "grasps_3d_train.png", "grasps_3d_eval.png")  # render.enabled=true, the default
EXPECTED_COLUMNS = {"grasp_id", "gripper", "object", "rel_x", "rel_y", "rel_z", "roll", "pitch", "yaw", "success"}


def runs(tmp_path: Path) -> pd.DataFrame:
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    return mlflow.search_runs(experiment_names=["graspexp"])


def test_all_stages_write_files_and_log_to_mlflow(small_cfg, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    metrics = run(small_cfg("render.enabled=true"), run_dir)  # the default, which SMALL turns off

    dataset = pd.read_parquet(run_dir / "dataset.parquet")
    assert EXPECTED_COLUMNS <= set(dataset.columns) and len(dataset) == 16
    assert pd.read_csv(run_dir / "dataset.csv")["grasp_id"].tolist() == dataset["grasp_id"].tolist()
    assert set(dataset["gripper"]) == {"two"} and set(dataset["object"]) == {"cube"}
    assert (run_dir / "model.skops").is_file() and (run_dir / "confusion_matrix_train.png").is_file()
    evaluation = pd.read_parquet(run_dir / "evaluation.parquet")
    assert len(evaluation) == 6
    assert {"predicted", "predicted_probability", "expected_probability"} <= set(evaluation.columns)
    assert "eval/ranking_roc_auc" in metrics and "eval/top_k_success" in metrics
    assert json.loads((run_dir / "metrics.json").read_text()) == pytest.approx(metrics, nan_ok=True)
    assert metrics["collect/success_rate"] == pytest.approx(dataset["success"].mean())
    assert 0.0 <= metrics["eval/majority_baseline"] <= 1.0 and "train/accuracy_mean" in metrics
    for stage in ("collect", "train", "evaluate"):  # what each stage cost, logged with its figures
        assert metrics[f"time/{stage}_wall_s"] > 0 and metrics[f"time/{stage}_cpu_s"] > 0

    logged = runs(tmp_path)
    assert len(logged) == 1
    row = logged.iloc[0]
    assert row["status"] == "FINISHED"
    assert row["tags.mlflow.runName"] == "two-cube-hemisphere_wide-random_forest"  # the sampler by its option
    assert row["tags.sampler"] == "hemisphere_wide"
    assert row["tags.gripper"] == "two" and row["params.collect.num_grasps"] == "16"
    assert row["metrics.eval/accuracy"] == pytest.approx(metrics["eval/accuracy"])
    assert row["metrics.time/train_cpu_s"] == pytest.approx(metrics["time/train_cpu_s"])
    artifacts = {a.path for a in mlflow.MlflowClient().list_artifacts(row["run_id"])}
    assert {"dataset", "model.skops", "confusion_matrix_train.png", "metrics.json", *PICTURES} <= artifacts
    assert all((run_dir / name).stat().st_size > 10_000 for name in PICTURES)
    # The model logged through mlflow.sklearn loads back and takes the dataset's raw columns.
    model_uri = mlflow.search_logged_models(experiment_ids=[row["experiment_id"]], output_format="list")[0].model_uri
    assert len(mlflow.sklearn.load_model(model_uri).predict(dataset)) == 16


def test_stages_run_one_at_a_time_from_files(small_cfg, tmp_path: Path) -> None:
    first = tmp_path / "collect"
    run(small_cfg("stage=collect", "tracking.enabled=false"), first)
    assert (first / "dataset.parquet").is_file() and not (first / "model.skops").exists()

    second = tmp_path / "train"
    metrics = run(small_cfg("stage=train", f"train.dataset={first / 'dataset.parquet'}", "tracking.enabled=false",
                            "render.enabled=false"), second)
    # Its own metrics, and what it cost: no other stage ran.
    assert {"time/train_wall_s", "time/train_cpu_s"} <= set(metrics) and "time/collect_wall_s" not in metrics
    assert all(name.startswith("train/") for name in metrics if not name.startswith("time/"))
    assert metrics["time/train_wall_s"] > 0 and metrics["time/train_cpu_s"] > 0

    third = tmp_path / "evaluate"
    metrics = run(small_cfg("stage=evaluate", f"evaluate.model={second / 'model.skops'}", "tracking.enabled=false",
                            "render.enabled=false"), third)
    assert metrics["eval/grasps"] == 6
    assert not [path for folder in (second, third) for path in folder.glob("grasps*.png")]  # render.enabled=false


def test_failed_stage_marks_the_mlflow_run_failed(small_cfg, tmp_path: Path) -> None:
    # The run's own dataset passes validation (it exists) and fails inside the train stage: one label only.
    (tmp_path / "run").mkdir()
    rows = {**{column: [0.0] * 8 for column in POSE_COLUMNS}, "grasp_id": range(8), "success": [True] * 8}
    pd.DataFrame(rows).to_parquet(tmp_path / "run" / "dataset.parquet")
    with pytest.raises(ConfigError, match="train.dataset"):
        run(small_cfg("stage=train"), tmp_path / "run")
    assert runs(tmp_path)["status"].tolist() == ["FAILED"]


def test_same_config_gives_the_same_dataset(small_cfg, tmp_path: Path) -> None:
    def collect(name: str, *overrides: str) -> pd.DataFrame:
        run(small_cfg("stage=collect", "tracking.enabled=false", "object=duck", "collect.num_grasps=6", *overrides),
            tmp_path / name)
        return pd.read_parquet(tmp_path / name / "dataset.parquet")

    first = collect("a")
    pd.testing.assert_frame_equal(first, collect("b"), check_exact=True)
    assert not collect("c", "seed=1")["rel_x"].equals(first["rel_x"])


@pytest.mark.slow
def test_fresh_grasps_simulated_while_the_model_trains_are_those_simulated_after(small_cfg, tmp_path: Path,
                                                                               caplog) -> None:
    # Two workers simulate the fresh grasps in the background during training; one runs them in this process after.
    def evaluated(name: str, workers: int) -> tuple[pd.DataFrame, dict[str, float]]:
        metrics = run(small_cfg("tracking.enabled=false", f"executor.workers={workers}", "evaluate.num_grasps=12"),
                      tmp_path / name)
        return pd.read_parquet(tmp_path / name / "evaluation.parquet"), metrics

    with caplog.at_level("INFO", logger="graspexp"):
        ahead, ahead_metrics = evaluated("ahead", 2)
    assert "simulated while the model trains" in caplog.text
    caplog.clear()
    with caplog.at_level("INFO", logger="graspexp"):
        after, after_metrics = evaluated("after", 1)
    assert "simulated while the model trains" not in caplog.text
    pd.testing.assert_frame_equal(ahead, after, check_exact=True)
    assert {k: v for k, v in ahead_metrics.items() if k.startswith("eval/")} == \
        {k: v for k, v in after_metrics.items() if k.startswith("eval/")}


def test_the_collections_trials_run_while_the_mlflow_run_opens(small_cfg, tmp_path: Path, monkeypatch) -> None:
    # Here the run waits to open until a chunk has finished: a collection that began only once it was open would
    # never get there. Its workers simulate while this process opens the run (and creates its store).
    run_dir = tmp_path / "run"
    opening = Tracker.start

    def start_once_a_chunk_is_in(tracker: Tracker, *args: object, **kwargs: object) -> Tracker:
        deadline = time.monotonic() + 60
        while not list((run_dir / "chunks" / "collect").glob("chunk_*.parquet")):
            assert time.monotonic() < deadline, "no chunk finished while the run was opening"
            time.sleep(0.05)
        return opening(tracker, *args, **kwargs)

    monkeypatch.setattr(Tracker, "start", start_once_a_chunk_is_in)
    metrics = run(small_cfg("stage=collect", "executor.workers=2"), run_dir)
    logged = runs(tmp_path)
    assert logged["status"].tolist() == ["FINISHED"] and logged["metrics.collect/grasps"].tolist() == [16]
    assert metrics["collect/grasps"] == 16


class _InterruptAtFirstMigration(logging.Handler):
    """Sends this process Ctrl-C as the store's first migration step is logged: while the migrations run, whatever
    the machine's speed (no timer racing them)."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.sent = False

    def emit(self, record: logging.LogRecord) -> None:
        if not self.sent:
            self.sent = True
            os.kill(os.getpid(), signal.SIGINT)


def test_ctrl_c_while_a_fresh_store_is_created_waits_for_it(tmp_path: Path) -> None:
    # Ctrl-C comes while the store's migrations run; it is raised once they are done, and the store opens: broken
    # off halfway, no later run could open it.
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    migrations = logging.getLogger("alembic.runtime.migration")
    interrupt, level = _InterruptAtFirstMigration(), migrations.level
    migrations.addHandler(interrupt)
    migrations.setLevel(logging.INFO)
    answered = signal.signal(signal.SIGINT, signal.default_int_handler)  # as a terminal's Python answers it, whatever
    try:  # the test process was left with
        with pytest.raises(KeyboardInterrupt):
            Tracker(uri, "graspexp", None).experiment_id()
    finally:
        signal.signal(signal.SIGINT, answered)
        migrations.removeHandler(interrupt)
        migrations.setLevel(level)
    assert interrupt.sent  # it came during the migrations
    assert mlflow.MlflowClient(uri).get_experiment_by_name("graspexp") is not None


@pytest.mark.parametrize(("moment", "overrides"), [
    ("simulated while the model trains", ["train.repeats=4", "classifier.grid=[{n_estimators:[200]}]"]),  # a training
    # that takes a while
    ("waiting for the fresh grasps", []),  # a quick one: the evaluate stage waits for them
])
@pytest.mark.slow
def test_ctrl_c_stops_the_fresh_grasps_simulated_beside_the_training(tmp_path: Path, moment: str,
                                                                     overrides: list[str]) -> None:
    # Ctrl-C reaches the job while its fresh grasps are simulated in the background, by the workers that ran the
    # collection: it ends at once, as from any stage, keeping the finished chunks, and no pool worker outlives it.
    run_dir = tmp_path / "run"
    job = subprocess.Popen([sys.executable, "run.py", *SMALL, f"hydra.run.dir={run_dir}", *tracking_overrides(tmp_path),
                            "executor.workers=2", "evaluate.num_grasps=300", *overrides],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=answers_ctrl_c)
    deadline = time.monotonic() + 120
    workers: list[int] = []
    seen: set[int] = set()
    while moment not in ((run_dir / "run.log").read_text() if (run_dir / "run.log").exists() else "") or not workers:
        assert time.monotonic() < deadline and job.poll() is None, f"the job never got to {moment!r}"
        workers = [pid for pid in children(job.pid) if is_pool_worker(pid)]
        seen.update(workers)
        time.sleep(0.05)
    assert len(seen) == 2  # the collection's two workers went on to the fresh grasps
    job.send_signal(signal.SIGINT)
    _, err = job.communicate(timeout=60)
    assert job.returncode == 130 and "Traceback" not in err, err
    log = (run_dir / "run.log").read_text()
    assert "simulated while the model trains" in log and "eval accuracy" not in log
    assert runs(tmp_path)["status"].tolist() == ["KILLED"]
    assert not any(map(alive, workers))
    assert len(list((run_dir / "chunks" / "evaluate").glob("chunk_*.parquet"))) < 30  # 300 grasps: 30 chunks

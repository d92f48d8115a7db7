"""Hydra multiruns as a user starts them: one parent MLflow run per sweep, a child per job, the report.

Every sweep is a real `python run.py -m ...` in a subprocess, on real PyBullet and a fresh SQLite store.
"""

from __future__ import annotations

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
from hydra import compose, initialize_config_dir
from mlflow.entities import Run

from conftest import CONF, ROOT, SMALL, answers_ctrl_c, compose_config, tracking_overrides
from graspexp.core.errors import ConfigError
from graspexp.core.settings import cores
from graspexp.learn.models import load_model
from graspexp.stages import run
from graspexp.tracking.sweep import PARENT_FILE, MlflowSweep

# 24 grasps: with 16 or 20 the two-finger gripper has fewer than the 4 failures on the duck that training needs.
pytestmark = pytest.mark.slow  # processes of their own: run.py jobs, sweeps, servers, docs generated

SWEEP_SMALL = [o for o in SMALL if not o.startswith(("gripper=", "object=", "collect.num_grasps="))]
SWEEP_SMALL.append("collect.num_grasps=24")
FOUR = [("two", "cube"), ("two", "duck"), ("three", "cube"), ("three", "duck")]  # Hydra's job order
SEED_REPORT_ORDER = FOUR[::-1]  # the preset's: the longest job first


def run_py(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "run.py", *args, *tracking_overrides(tmp_path), f"hydra.sweep.dir={tmp_path / 'sweep'}"]
    return subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)


def client(tmp_path: Path) -> mlflow.MlflowClient:
    return mlflow.MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")


def sweep_runs(tmp_path: Path) -> tuple[Run, list[Run]]:
    """The sweep's parent run and its children in job order; nothing else is in the experiment."""
    experiment = client(tmp_path).get_experiment_by_name("graspexp")
    runs = client(tmp_path).search_runs([experiment.experiment_id])
    (parent,) = [r for r in runs if "mlflow.parentRunId" not in r.data.tags]
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parent.info.run_id]
    assert len(children) == len(runs) - 1
    return parent, sorted(children, key=lambda r: int(r.data.tags["sweep.job"]))


def check_four_jobs(parent: Run, children: list[Run], order: list[tuple[str, str]] = FOUR) -> None:
    assert parent.info.status == "FINISHED"
    assert [(c.data.tags["gripper"], c.data.tags["object"]) for c in children] == order
    for number, (child, (gripper, obj)) in enumerate(zip(children, order)):
        assert child.info.status == "FINISHED"
        assert child.data.tags["sweep.job"] == str(number)
        assert {f"gripper={gripper}", f"object={obj}"} <= set(child.data.tags["sweep.overrides"].split())
        assert child.data.params["gripper.name"] == gripper and child.data.params["object.name"] == obj
        assert {"collect/success_rate", "train/accuracy_mean", "train/precision_std", "train/recall_mean",
                "eval/accuracy", "eval/majority_baseline"} <= set(child.data.metrics)


def check_at_a_glance(tmp_path: Path, parent: Run, children: list[Run], order: list[tuple[str, str]] = FOUR) -> None:
    """What the MLflow UI shows first: the jobs' varied overrides as `Sweep.*` params, their headline metrics
    again under `Headline/`, the parent's means of those, its job count and the report's tables as its note."""
    assert parent.data.tags["sweep.varied"] == "gripper object"
    for child, (gripper, obj) in zip(children, order):
        assert {k: v for k, v in child.data.params.items() if k.startswith("Sweep.")} == {
            "Sweep.gripper": gripper, "Sweep.object": obj}
        assert child.data.tags["sweep.varied"] == f"gripper={gripper} object={obj}"
        assert child.data.metrics["Headline/eval_accuracy"] == child.data.metrics["eval/accuracy"]
    accuracies = [child.data.metrics["eval/accuracy"] for child in children]
    assert parent.data.metrics["Headline/eval_accuracy"] == pytest.approx(sum(accuracies) / 4)
    assert parent.data.metrics["Sweep/eval_accuracy_max"] == max(accuracies)
    assert parent.data.metrics["Sweep/jobs"] == parent.data.metrics["Sweep/jobs_finished"] == 4
    check_report(parent_report(tmp_path, parent), children)  # report.after_sweep: on by default
    assert "| Gripper | Object |" in parent.data.tags["mlflow.note.content"]


def tables(markdown: str) -> list[dict[tuple[str, ...], list[str]]]:
    """The report's tables, each {(gripper, object[, variant]): the other cells}."""
    found = []
    for block in markdown.split("\n\n"):
        lines = [line.strip("|").split("|") for line in block.splitlines() if line.startswith("|")]
        if lines:
            keys = 3 if lines[0][2].strip() == "Variant" else 2
            cells = [[cell.strip() for cell in line] for line in lines[2:]]
            found.append({tuple(row[:keys]): row[keys:] for row in cells})
    return found


def check_report(markdown: str, children: list[Run]) -> None:
    """Table 2: accuracy, precision, recall as mean ± std over splits; table 3: fresh grasps against the baseline."""
    splits, fresh = tables(markdown)
    assert len(splits) == len(fresh) == len(children)
    for child in children:
        key, m = (child.data.tags["gripper"], child.data.tags["object"]), child.data.metrics
        assert splits[key] == [f"{m[f'train/{n}_mean']:.3f} ± {m[f'train/{n}_std']:.3f}"
                               for n in ("accuracy", "precision", "recall")]
        assert fresh[key][:3] == [f"{m['eval/grasps']:.0f}", f"{m['eval/accuracy']:.3f}",
                                  f"{m['eval/majority_baseline']:.3f}"]


def parent_report(tmp_path: Path, parent: Run) -> str:
    c = client(tmp_path)
    assert {a.path for a in c.list_artifacts(parent.info.run_id, "report")} == {"report/report.md", "report/report.png"}
    return Path(c.download_artifacts(parent.info.run_id, "report/report.md", str(tmp_path))).read_text()


def test_seed_report_preset_runs_the_four_jobs_side_by_side_and_the_report_stage_reads_them(tmp_path: Path) -> None:
    done = run_py(tmp_path, "experiment=seed_report", *SWEEP_SMALL, "executor.workers=auto")  # a multirun without -m
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    parent, children = sweep_runs(tmp_path)
    check_four_jobs(parent, children, SEED_REPORT_ORDER)
    check_at_a_glance(tmp_path, parent, children, SEED_REPORT_ORDER)
    assert (tmp_path / "sweep" / "report" / "report.png").stat().st_size > 0
    assert parent.data.metrics["time/report_wall_s"] > 0  # the sweep's report timed like a stage
    # Two jobs side by side (joblib workers): each job's `auto` workers are its half of the cores (1 on 2 cores: no
    # pool); explicit counts run pools inside a joblib worker (test_collect).
    share = max(1, cores() // min(2, cores()))
    assert [child.data.metrics["collect/executor_workers"] for child in children] == [share] * 4
    # Two workers ran four jobs, so each reused its process: every run holds its own job's dataset, all of it run.
    for child in children:
        path = client(tmp_path).download_artifacts(child.info.run_id, "dataset/dataset.parquet", str(tmp_path))
        dataset = pd.read_parquet(path)
        assert {(g, o) for g, o in zip(dataset["gripper"], dataset["object"])} == {
            (child.data.tags["gripper"], child.data.tags["object"])}
        assert "failed" not in set(dataset["outcome"])

    metrics = run(compose_config([*tracking_overrides(tmp_path), "stage=report", f"report.sweep={parent.info.run_id}"]),
                  tmp_path / "report")
    assert {k: v for k, v in metrics.items() if not k.startswith("time/")} == {"report/runs": 4.0}
    assert (tmp_path / "report" / "report.md").read_text() == parent_report(tmp_path, parent)
    check_report(parent_report(tmp_path, parent), children)
    assert client(tmp_path).get_run(parent.info.run_id).info.status == "FINISHED"  # logging the report kept it

    # The whole experiment's report: the same four runs (the parent has no metrics), in a run of its own.
    again = run(compose_config([*tracking_overrides(tmp_path), "stage=report"]), tmp_path / "all")
    assert {k: v for k, v in again.items() if not k.startswith("time/")} == \
        {k: v for k, v in metrics.items() if not k.startswith("time/")}
    check_report((tmp_path / "all" / "report.md").read_text(), children)
    (own,) = client(tmp_path).search_runs([parent.info.experiment_id], "tags.stage = 'report'")
    assert own.info.status == "FINISHED" and own.info.run_name == "report-graspexp"
    assert {a.path for a in client(tmp_path).list_artifacts(own.info.run_id, "report")} == {
        "report/report.md", "report/report.png"}


def test_failed_jobs_are_marked_failed_while_a_hyperparameter_sweep_goes_on(tmp_path: Path, caplog) -> None:
    data = tmp_path / "data"
    run(compose_config([*SWEEP_SMALL, "gripper=two", "object=cube", "stage=collect", "tracking.enabled=false"]), data)
    missing = tmp_path / "missing.parquet"
    # classifier.grid=[{}]: no search, so the swept n_estimators is what gets fitted.
    done = run_py(tmp_path, "-m", "gripper=two", "object=cube", "stage=train", "train.splits=2", "train.cv_folds=2",
                  f"train.dataset={missing},{data / 'dataset.parquet'}", "classifier.params.n_estimators=5,10",
                  "classifier.grid=[{}]")
    assert done.returncode == 1
    errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert errors[:2] == [f"error: train.dataset='{missing}' is not valid: expected an existing dataset.parquet or "
                          "dataset.csv file"] * 2
    assert errors[2].startswith("error: 2 of 4 sweep jobs failed (job 0 FAILED, job 1 FAILED)")

    parent, children = sweep_runs(tmp_path)
    assert parent.info.status == "FAILED"
    assert [c.info.status for c in children] == ["FAILED", "FAILED", "FINISHED", "FINISHED"]
    for child, trees in zip(children[2:], (5, 10)):
        assert child.data.params["classifier.params.n_estimators"] == str(trees)
        path = client(tmp_path).download_artifacts(child.info.run_id, "model.skops", str(tmp_path / child.info.run_id))
        model = load_model(path)
        assert model.named_steps["classifier"].n_estimators == trees

    with caplog.at_level(logging.INFO, logger="graspexp"):
        run(compose_config([*tracking_overrides(tmp_path), "stage=report", f"report.sweep={parent.info.run_id}"]),
            tmp_path / "report")
    assert any(str(tmp_path / "report" / "report.md") in record.message for record in caplog.records)  # said where
    markdown = (tmp_path / "report" / "report.md").read_text()
    splits, _ = tables(markdown)
    assert set(splits) == {("two", "cube", "classifier.params.n_estimators=5"),
                           ("two", "cube", "classifier.params.n_estimators=10")}
    assert markdown.count("FAILED") == 2 and str(missing) in markdown


def test_ctrl_c_in_a_sweep_marks_the_job_and_the_sweep_killed(tmp_path: Path) -> None:
    # Hydra's end-of-sweep hook never runs after an interrupt, so the job closes its parent run itself.
    command = [sys.executable, "run.py", "-m", "gripper=two", "object=cube,duck", "stage=collect",
               "collect.num_grasps=60", "collect.progress=false", "protocol.hold_duration=0.5",
               *tracking_overrides(tmp_path), f"hydra.sweep.dir={tmp_path / 'sweep'}"]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=answers_ctrl_c)
    chunks = tmp_path / "sweep" / "0_two-cube" / "chunks" / "collect"
    deadline = time.monotonic() + 120
    while len(list(chunks.glob("chunk_*.parquet"))) < 2:
        assert time.monotonic() < deadline and process.poll() is None, "the first job wrote no chunks"
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and "collect.resume=true" in err and "Traceback" not in err
    parent, children = sweep_runs(tmp_path)
    assert parent.info.status == "KILLED"
    assert [child.info.status for child in children] == ["KILLED"]  # the second job never started


def test_submitit_local_launcher_runs_the_jobs_as_child_runs(tmp_path: Path) -> None:
    done = run_py(tmp_path, "-m", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5", *SWEEP_SMALL,
                  "gripper=two", "object=cube", "stage=collect", "collect.num_grasps=4")
    assert done.returncode == 0, done.stderr
    parent, (child,) = sweep_runs(tmp_path)
    assert parent.info.status == child.info.status == "FINISHED"
    assert child.data.metrics["collect/grasps"] == 4
    assert list((tmp_path / "sweep" / ".submitit").glob("*/*_log.out"))  # it really went through submitit


def test_slurm_launcher_option_sets_partition_time_and_cpus() -> None:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["hydra/launcher=slurm"], return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert (launcher.partition, launcher.timeout_min, launcher.cpus_per_task) == ("cpu", 60, 4)


def test_a_job_leaves_no_active_run_and_no_tracking_uri_behind(small_cfg, tmp_path: Path) -> None:
    """A joblib worker runs one job after another in its process: nothing of one may reach the next."""
    before = mlflow.get_tracking_uri(), os.environ.get("MLFLOW_TRACKING_URI")

    def untouched() -> bool:
        now = mlflow.get_tracking_uri(), os.environ.get("MLFLOW_TRACKING_URI")
        return mlflow.active_run() is None and now == before

    run(small_cfg("stage=collect", "collect.num_grasps=4"), tmp_path / "ok")
    assert untouched()
    with pytest.raises(ConfigError):  # a valid config: loading the model fails inside the job's run
        run(small_cfg("stage=evaluate", "evaluate.model=models:/m-missing"), tmp_path / "failed")
    assert untouched()
    statuses = {r.data.tags["stage"]: r.info.status for r in client(tmp_path).search_runs(
        [client(tmp_path).get_experiment_by_name("graspexp").experiment_id])}
    assert statuses == {"collect": "FINISHED", "evaluate": "FAILED"}


def test_a_sweep_with_a_tracking_uri_mlflow_cannot_open_stops_before_its_parent_run(tmp_path: Path, capsys) -> None:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        overrides = ["tracking.uri=ftp://example.invalid/x", f"hydra.sweep.dir={tmp_path / 's'}"]
        cfg = compose(config_name="config", overrides=overrides, return_hydra_config=True)
    with pytest.raises(SystemExit) as stopped:
        MlflowSweep().on_multirun_start(config=cfg)
    assert stopped.value.code == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("error: tracking.uri='ftp://example.invalid/x' is not valid: expected sqlite:///")
    assert not (tmp_path / "s" / PARENT_FILE).exists()


def test_a_sweep_without_tracking_says_it_writes_no_report(tmp_path: Path) -> None:
    done = run_py(tmp_path, "-m", "gripper=two", "object=cube,duck", "stage=collect", "collect.num_grasps=2",
                  "tracking.enabled=false", *SWEEP_SMALL[:1])
    assert done.returncode == 0, done.stderr
    assert "writes no report" in done.stdout + done.stderr and not (tmp_path / "sweep" / "report").exists()

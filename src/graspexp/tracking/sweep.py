"""Hydra multiruns in MLflow: one parent run per sweep, each job a child run tagged with its number and overrides.

`MlflowSweep` is a Hydra callback (conf/hydra/callbacks/mlflow_sweep.yaml). It runs in the process that
launches the sweep, before any job: it creates the store, the experiment and the parent run there once, so
parallel jobs never race to create a fresh SQLite store, and writes the parent's id into the sweep
directory, where every job finds it whatever the launcher and host, beside the config keys the sweep varies
(each job logs its values of them as `Sweep.<key>` params and names its run by them). When the sweep ends the
parent gets the sweep's summary metrics (`sweep/...`), the report and, as its description, the report's tables
(`report.after_sweep`), so the MLflow UI shows the sweep at a glance; then it is closed: FINISHED, or FAILED if a
job failed (KILLED, by `record_interrupt`, when Ctrl-C or SIGTERM ends the sweep). A tracking server gone by then
is one line and TrackingFault's exit status, not a warning Hydra would end the sweep with status 0 after.
A failed job never stops the sweep: run.py logs it and `record_failure` makes sure it shows as a FAILED child.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from hydra.core.override_parser.types import Override
from hydra.experimental.callback import Callback
from hydra.types import RunMode
from omegaconf import DictConfig

from graspexp.core.clock import Clock
from graspexp.core.errors import ConfigError, TrackingFault
from graspexp.core.settings import parsed_overrides, plain, settings_from
from graspexp.tracking.naming import SweepJob, configured_names, run_name, run_tags
from graspexp.tracking.report import compared_rows, report_sweep, summarise_sweep
from graspexp.tracking.tracker import Tracker, TrackingSettings

log = logging.getLogger("graspexp")

PARENT_FILE = "mlflow_parent_run_id"
VARIED_FILE = "sweep_varied_keys"  # the config keys the sweep varies, one a line, for every job to read


def tracker_for(config: DictConfig) -> Tracker:
    """The tracker of a composed config's `tracking` section (its values checked)."""
    return Tracker.from_settings(settings_from(TrackingSettings, plain(config.tracking), "tracking",
                                               lambda key: None))


def sweep_dir(hydra_cfg: DictConfig) -> Path:
    """The sweep directory, absolute (jobs may run with another working directory)."""
    return Path(hydra_cfg.runtime.cwd, hydra_cfg.sweep.dir)


def sweep_overrides(config: DictConfig) -> list[Override]:
    """A multirun's overrides as the basic sweeper combines them: its params (a preset's `hydra.sweeper.params`),
    then the command line's, each of which replaces the params' value for its key."""
    params = config.hydra.sweeper.get("params") or {}
    overrides = [*(f"{key}={value}" for key, value in params.items()), *config.hydra.overrides.task]
    return list({o.key_or_group: o for o in parsed_overrides(overrides)}.values())


def varied_keys(config: DictConfig) -> list[str]:
    """The config keys a sweep gives more than one value: its command line's sweeps (a,b; range; choice) and its
    sweeper's params (a preset's `hydra.sweeper.params`) that the command line leaves as they are."""
    return [o.key_or_group for o in sweep_overrides(config) if o.is_sweep_override()]


def sweep_job(hydra_cfg: DictConfig) -> SweepJob | None:
    """The multirun job this process runs, from its Hydra config; None for a single run."""
    if hydra_cfg.mode != RunMode.MULTIRUN:
        return None
    pointer, varied = sweep_dir(hydra_cfg) / PARENT_FILE, sweep_dir(hydra_cfg) / VARIED_FILE
    parent = pointer.read_text().strip() if pointer.is_file() else None
    keys = varied.read_text().split() if varied.is_file() else []
    own = {o.key_or_group: o.get_value_element_as_str() for o in parsed_overrides(list(hydra_cfg.overrides.task))}
    return SweepJob(int(hydra_cfg.job.num), tuple(hydra_cfg.overrides.task), parent,
                    tuple((key, own[key]) for key in keys if key in own))


def _tracked(cfg: DictConfig, job: SweepJob) -> bool:
    """The job belongs to a sweep with an MLflow parent run to record it under."""
    return job.parent_run_id is not None and cfg.tracking.enabled is True


def record_failure(cfg: DictConfig, job: SweepJob, error: BaseException) -> None:
    """A FAILED child run for a job that failed before its own run opened (its config did not validate)."""
    if not _tracked(cfg, job):
        return
    try:
        tracker = tracker_for(cfg)
        experiment_id = tracker.experiment_id()
        own = f"tags.mlflow.parentRunId = '{job.parent_run_id}' and tags.`sweep.job` = '{job.number}'"
        if tracker.search(experiment_id, own):
            return  # it opened, and its `with` block marked it FAILED
        names = configured_names(cfg)
        tags = {**run_tags(names, cfg.stage, job), "mlflow.parentRunId": job.parent_run_id, "error": str(error)}
        run = tracker.client.create_run(experiment_id, run_name=run_name(names, job), tags=tags)
        tracker.client.set_terminated(run.info.run_id, "FAILED")
    except Exception:  # noqa: BLE001 - the job has failed already; its log says why
        log.warning("sweep job %d: could not record its failure in MLflow", job.number, exc_info=True)


def record_interrupt(cfg: DictConfig, job: SweepJob) -> None:
    """Mark the sweep's parent run KILLED: an interrupt ends the sweep before Hydra's end-of-sweep hook."""
    if not _tracked(cfg, job):
        return
    try:
        tracker_for(cfg).client.set_terminated(job.parent_run_id, "KILLED")
    except Exception:  # noqa: BLE001 - the sweep is ending anyway; its log says why
        log.warning("sweep job %d: could not mark the parent run killed in MLflow", job.number, exc_info=True)


class MlflowSweep(Callback):
    """Opens the sweep's parent MLflow run on multirun start and closes it on multirun end.

    Hydra turns a callback's exceptions into warnings, so an error that must stop the sweep exits instead.
    """

    def __init__(self) -> None:
        self.parent_run_id: str | None = None
        self.experiment_id: str | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        directory = sweep_dir(config.hydra)
        for stale in (PARENT_FILE, VARIED_FILE):  # an earlier sweep's, in a reused directory
            (directory / stale).unlink(missing_ok=True)
        try:
            tracker = tracker_for(config)
            if not tracker.enabled:
                if config.report.after_sweep:
                    log.warning("tracking.enabled=false: this sweep writes no report (the report compares the jobs' "
                                "MLflow runs); each job's figures are in its metrics.json under %s", directory)
                return
            self.experiment_id = tracker.experiment_id()
        except ConfigError as error:
            log.error("%s", error)
            print(f"error: {error}", file=sys.stderr)
            raise SystemExit(2) from error
        varied = varied_keys(config)
        tags = {"sweep.dir": str(directory), "sweep.overrides": " ".join(config.hydra.overrides.task),
                "sweep.varied": " ".join(varied)}
        run = tracker.client.create_run(self.experiment_id, run_name=f"sweep-{directory.name}", tags=tags)
        self.parent_run_id = run.info.run_id
        directory.mkdir(parents=True, exist_ok=True)
        (directory / VARIED_FILE).write_text("".join(f"{key}\n" for key in varied))
        (directory / PARENT_FILE).write_text(self.parent_run_id)
        log.info("MLflow parent run %s; its report: python run.py stage=report report.sweep=%s",
                 self.parent_run_id, self.parent_run_id)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if self.parent_run_id is None:
            return
        tracker = tracker_for(config)
        try:
            children = tracker.search(self.experiment_id, f"tags.mlflow.parentRunId = '{self.parent_run_id}'")
        except TrackingFault as error:
            message = (f"{error} as the sweep ended: its parent run {self.parent_run_id} stays RUNNING and the jobs' "
                       f"logs under {sweep_dir(config.hydra)} say which failed; once the server is back, rerun the "
                       "same command plus collect.resume=true (finished grasps are kept)")
            log.error("%s", message)
            print(f"error: {message}", file=sys.stderr)
            raise SystemExit(error.exit_status) from error
        failed = sorted((int(run.data.tags.get("sweep.job", -1)), run.info.status)
                        for run in children if run.info.status != "FINISHED")
        try:
            summarise_sweep(tracker, self.parent_run_id, children)
            if config.report.after_sweep and compared_rows(children):
                with Clock() as clock:
                    report = report_sweep(tracker, self.parent_run_id, sweep_dir(config.hydra) / "report")
                tracker.log_metrics_to(self.parent_run_id,  # timed as each stage is
                                       {f"time/{key}": value for key, value in clock.metrics("report").items()})
                log.info("sweep report: %s", report.markdown)
        finally:
            status = "FAILED" if failed or not children else "FINISHED"
            tracker.client.set_terminated(self.parent_run_id, status)
        if failed or not children:
            jobs = ", ".join(f"job {number} {status}" for number, status in failed)
            problem = f"{len(failed)} of {len(children)} sweep jobs failed ({jobs})" if failed else \
                "no sweep job logged a run"
            message = f"{problem}; MLflow parent run {self.parent_run_id}"
            log.error("%s", message)
            print(f"error: {message}", file=sys.stderr)
            raise SystemExit(1)

"""Stages: the job composes simulation, execution, learning and tracking into the stages registered in
graspexp.stages.stage (collect, train, evaluate, audit, report, replay; `all` is the first three).

`run` checks the whole config first (graspexp.stages.settings and .checks), so nothing is simulated, logged
or written for a config that cannot finish; then runs the stages `stage` names, one after another, logging
each one's wall and CPU seconds (`time/<stage>_wall_s`, `time/<stage>_cpu_s`). A stage's `ahead` work starts as
the stage before it does, the first stage's as the job's MLflow run opens: the collection's trials run while this
process opens the run, and the evaluation's fresh grasps are simulated while the model trains, by the workers that
ran the collection (the executor keeps them for the job). A stage that reads
another run's file takes that file's scene (graspexp.stages.scene), and a run folder named after the configured
scene is renamed after the scene used.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Collection, Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from graspexp.core.clock import Clock
from graspexp.stages.checks import check
from graspexp.stages.job import Job
from graspexp.stages.scene import Scene, of_source
from graspexp.stages.settings import Settings
from graspexp.stages.stage import Stage, sequence
from graspexp.tracking.naming import SweepJob

log = logging.getLogger("graspexp")


def run(cfg: DictConfig, run_dir: Path, sweep: SweepJob | None = None, chosen: Collection[str] = (),
        moved: Callable[[Path], None] | None = None) -> dict[str, float]:
    """Run the stages `cfg.stage` names; returns every stage-prefixed metric (also in metrics.json).

    In a multirun, `sweep` makes the job's MLflow run a child of the sweep's parent run. `chosen`: the config
    sections the command line set, which a file's scene does not replace. `moved` is told the run folder's new
    path when it is renamed after the scene it runs.
    """
    configured = Settings.from_config(cfg)
    stages = sequence(configured.stage)
    scene = Scene(of_source(configured, stages, chosen))
    check(scene, run_dir, stages)  # before anything is simulated, logged or written
    renamed = _named_after(run_dir, configured, scene, stages)
    if renamed != run_dir and moved is not None:
        moved(renamed)
    job = Job(scene, renamed, sweep)
    with job.executor.keeping():
        try:
            _run_stages(job, stages)
        finally:  # a stage that failed or was interrupted: work started for a later one stops too
            for work in job.ahead.values():
                work.cancel()
    return job.metrics


def _run_stages(job: Job, stages: tuple[Stage, ...]) -> None:
    """Each stage in turn inside the job's MLflow run, timed: what it cost, its worker processes included, to compare
    runs and find the slow stage. The first stage starts before the run opens, with its own ahead work (a
    collection's trials, on the executor's workers), so those cores are busy while this process opens the run and,
    the first time, creates its store; its time includes the opening."""
    following = (*stages[1:], None)
    clock = _start(job, stages[0], stages[0], following[0])
    with job.tracked(opens_run=all(stage.opens_run for stage in stages)):
        for number, (stage, after) in enumerate(zip(stages, following)):
            if number:
                clock = _start(job, stage, after)
            stage.run(job)
            job.log_metrics("time", clock.stop().metrics(stage.name))
            job.write_metrics()
        tracked = f" (MLflow run {job.tracker.run_id} at {job.tracker.uri})" if job.tracker.run_id else ""
        log.info("done: this run's files are in %s%s", job.run_dir, tracked)


def _start(job: Job, stage: Stage, *ahead_of: Stage | None) -> Clock:
    """Log `stage`, start its clock, then the ahead work of the stages in `ahead_of`."""
    log.info("stage %s", stage.name)
    clock = Clock().start()
    for later in ahead_of:
        if later is not None and later.ahead is not None:
            started = later.ahead(job)
            if started is not None:
                job.ahead[later.name] = started
    return clock


def _named_after(run_dir: Path, configured: Settings, scene: Scene, stages: tuple[Stage, ...]) -> Path:
    """The run folder, renamed when Hydra named it after the configured scene (`<time>_<gripper>-<object>`, as
    conf/config.yaml's hydra.run.dir) and the job runs another: a file's scene (a replayed grasp's), or none at
    all (a report: `_report`)."""
    suffix = _suffix(configured.gripper, configured.object)
    if all(stage.scene for stage in stages):
        used = _suffix(scene.settings.gripper, scene.settings.object)
    else:
        used = "_" + "-".join(stage.name for stage in stages)
    renamed = run_dir.with_name(run_dir.name.removesuffix(suffix) + used)
    if not run_dir.name.endswith(suffix) or renamed == run_dir or renamed.exists() or not run_dir.is_dir():
        return run_dir
    run_dir.rename(renamed)  # Hydra's log file moves with it: an open file is kept by its inode
    log.info("run folder %s (the scene it runs)", renamed)
    return renamed


def _suffix(gripper: Mapping[str, Any], obj: Mapping[str, Any]) -> str:
    return f"_{gripper.get('name')}-{obj.get('name')}"

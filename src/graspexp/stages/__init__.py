"""Stages: the job composes simulation, learning and tracking into collect, train, evaluate, audit, report and
replay.

`run` checks the whole config first (graspexp.stages.settings and .checks), so nothing is simulated, logged
or written for a config that cannot finish; then runs the stages `stage` names, one after another, logging
each one's wall and CPU seconds (`time/<stage>_wall_s`, `time/<stage>_cpu_s`).
"""

from __future__ import annotations

import logging
from pathlib import Path

from omegaconf import DictConfig

from graspexp.core.clock import Clock
from graspexp.core.errors import ConfigError
from graspexp.stages import audit, collect, evaluate, replay, report, train
from graspexp.stages.checks import check
from graspexp.stages.job import Job, Stage
from graspexp.stages.scene import Scene
from graspexp.stages.settings import Settings
from graspexp.tracking.naming import SweepJob

log = logging.getLogger("graspexp")

STAGES: dict[str, tuple[Stage, ...]] = {
    "all": (collect.STAGE, train.STAGE, evaluate.STAGE),
    "collect": (collect.STAGE,),
    "train": (train.STAGE,),
    "evaluate": (evaluate.STAGE,),
    "audit": (audit.STAGE,),
    "report": (report.STAGE,),
    "replay": (replay.STAGE,),
}


def run(cfg: DictConfig, run_dir: Path, sweep: SweepJob | None = None) -> dict[str, float]:
    """Run the stages `cfg.stage` names; returns every stage-prefixed metric (also in metrics.json).

    In a multirun, `sweep` makes the job's MLflow run a child of the sweep's parent run.
    """
    scene = Scene(Settings.from_config(cfg))
    if scene.settings.stage not in STAGES:
        raise ConfigError("stage", scene.settings.stage, f"one of {', '.join(STAGES)}")
    stages = STAGES[scene.settings.stage]
    check(scene, run_dir, [stage.name for stage in stages])  # before anything is simulated, logged or written
    job = Job(scene, run_dir, sweep)
    with job.tracked(opens_run=all(stage.opens_run for stage in stages)):
        for stage in stages:
            log.info("stage %s", stage.name)
            with Clock() as clock:
                stage.run(job)
            # What the stage cost, its worker processes included: compare runs and find the slow stage.
            job.log_metrics("time", clock.metrics(stage.name))
            job.write_metrics()
    return job.metrics

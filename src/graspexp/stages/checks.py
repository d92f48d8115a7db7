"""What the settings' types and bounds cannot say, checked before anything is simulated, logged or written.

A typo can otherwise surface hours into a collection, or never. Settings.from_config has checked every key's type
and bounds; here, for the stages a job runs, as each declares them (graspexp.stages.stage): the components are built
as the stages will build them (their files parsed, each object the stages simulate prepared: settled and sampled),
the run directory is tried, the files the stages read are loaded and checked or known to be written by an earlier
stage, each stage's own checks run, and a tracking server is asked whether it answers. Every failure is one
ConfigError.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

from graspexp.core.errors import ConfigError
from graspexp.stages.scene import Scene
from graspexp.stages.stage import Stage
from graspexp.tracking.tracker import check_reachable


def check(scene: Scene, run_dir: Path, stages: Sequence[Stage]) -> None:
    """Raise ConfigError for the first problem of a job running `stages` into `run_dir`."""
    settings = scene.settings
    names = [stage.name for stage in stages]
    for stage in stages:
        if stage.one_object and len(scene.library) > 1:
            raise ConfigError("stage", settings.stage, f"a stage that runs on an object set (not {stage.name}: it "
                              "reads one object)", f"{stage.name} one object of it: object=<its option>")
    scene.gripper  # noqa: B018 - built now: its model file checked, a generated hand written
    scene.features  # noqa: B018 - the feature set built, its parameters judged
    scene.executor  # noqa: B018 - built now: executor=ray without Ray installed fails before anything runs
    _check_output_dir(run_dir)
    for number, stage in enumerate(stages):
        if stage.check is not None:
            stage.check(scene, run_dir, names)
        _check_inputs(settings, run_dir, stage, stages[:number])
        if stage.simulates is not None:
            stage.simulates(scene).members  # noqa: B018 - each object's files, rest, hulls and sampler
    if settings.tracking.enabled and any(stage.opens_run for stage in stages):
        check_reachable(settings.tracking.uri)  # the collection's trials start as the job's MLflow run opens


def _check_output_dir(run_dir: Path) -> None:
    """Fail now, not after the collection, when the run directory cannot take files."""
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=run_dir).close()
    except OSError as error:
        raise ConfigError("run directory", str(run_dir), f"a writable directory ({error.strerror})",
                          "choose another with hydra.run.dir=...") from error


def _check_inputs(settings: object, run_dir: Path, stage: Stage, earlier: Sequence[Stage]) -> None:
    """The files `stage` reads: each one named in the config loads, and each left to the run (null) is written by an
    `earlier` stage of the job or is in the run directory already."""
    for read in stage.reads:
        section, _, name = read.key.partition(".")
        value = getattr(getattr(settings, section), name)
        if value is not None:
            if not read.loaded_later(str(value)):
                read.load(str(value))
        elif not any(read.file in before.writes for before in earlier) and not (run_dir / read.file).is_file():
            raise ConfigError(read.key, None, f"{read.what} for stage={stage.name}",
                              f"e.g. {read.key}=outputs/runs/<run>/{read.file}{read.example}")

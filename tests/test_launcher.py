"""A sweep's jobs under Hydra's joblib launcher (graspexp.launcher): their share of the cores, and workers warmed
as the sweep starts, then reused by the real launcher for its jobs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra._internal.callbacks import Callbacks
from hydra._internal.config_loader_impl import ConfigLoaderImpl
from hydra._internal.utils import create_config_search_path
from hydra.core.utils import JobReturn
from hydra.types import HydraContext
from hydra.utils import instantiate
from joblib.externals.loky import get_reusable_executor
from omegaconf import DictConfig, open_dict

from conftest import CONF, ROOT, alive, answers_ctrl_c, children, tracking_overrides
from graspexp.cli import SWEEP_KEPT
from graspexp.config import register_schemas
from graspexp.core.settings import cores, process_count, share_cores
from graspexp.launcher import JOB_MODULES, WARM_THREAD, WarmWorkers, jobs_at_once, sweep_size
from graspexp.tracking.sweep import PARENT_FILE, varied_keys

pytestmark = pytest.mark.slow  # processes of their own: run.py jobs, sweeps, servers, docs generated


def hydra_config(*overrides: str) -> DictConfig:
    register_schemas()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=True)


def test_joblib_jobs_share_the_cores_and_other_launchers_give_each_job_all_of_them() -> None:
    def at_once(*overrides: str) -> int:
        return jobs_at_once(hydra_config(*overrides).hydra)

    assert at_once("experiment=seed_report") == 2
    assert at_once("experiment=seed_report", "hydra.launcher.n_jobs=-1") == cores()  # joblib's one per core
    assert at_once("experiment=seed_report", "hydra/launcher=basic") == 1
    assert at_once("hydra/launcher=joblib") == 1  # a single run, whatever launcher a sweep would use
    try:
        share_cores(2)
        assert process_count("auto") == max(1, cores() // min(2, cores())) and process_count(3) == 3
    finally:
        share_cores(1)
    assert process_count("auto") == cores()


def test_a_sweeps_jobs_and_varied_keys_are_the_presets_sweeps_as_the_command_line_changes_them() -> None:
    def sweep(*command_line: str) -> tuple[int | None, list[str]]:
        cfg = hydra_config("experiment=seed_report")
        with open_dict(cfg):
            cfg.hydra.overrides.task = list(command_line)  # what `run.py -m` hands the callbacks
        return sweep_size(cfg), varied_keys(cfg)

    assert sweep() == (4, ["gripper", "object"])
    assert sweep("seed=1,2,3") == (12, ["gripper", "object", "seed"])
    assert sweep("gripper=two") == (2, ["object"])  # one gripper instead of the preset's two


def launch(cfg: DictConfig) -> list[tuple[int, list[str]]]:
    """Two jobs of the sweep through Hydra's own JoblibLauncher, as `run.py -m` runs them, in fresh workers unless
    a warm-up started some; what `probe` found in each."""
    modules = JOB_MODULES

    def probe(cfg: DictConfig) -> tuple[int, list[str]]:
        """A job's task function: its process, and which of a job's modules that process had not imported yet.
        Local, so it is pickled by value and a worker imports nothing of this suite to run it."""
        return os.getpid(), [name for name in modules if name not in sys.modules]

    launcher = instantiate(cfg.hydra.launcher)
    loader = ConfigLoaderImpl(config_search_path=create_config_search_path(str(CONF)))
    launcher.setup(hydra_context=HydraContext(config_loader=loader, callbacks=Callbacks()), task_function=probe,
                   config=cfg)
    returns: list[JobReturn] = launcher.launch([["gripper=three", "object=duck"], ["gripper=two", "object=cube"]],
                                               initial_job_idx=0)
    return [job.return_value for job in returns]


def stop_workers() -> None:
    get_reusable_executor(max_workers=2).shutdown(wait=True, kill_workers=True)


def test_the_launcher_runs_its_jobs_in_the_workers_warmed_as_the_sweep_started(tmp_path: Path) -> None:
    cfg = hydra_config("experiment=seed_report", f"paths.outputs={tmp_path}", f"paths.multirun={tmp_path}/multirun",
                       "tracking.enabled=false")
    stop_workers()
    cold = launch(cfg)
    assert any(missing for _, missing in cold)  # without the warm-up, a job imports them itself
    stop_workers()
    WarmWorkers().on_multirun_start(config=cfg)
    for thread in threading.enumerate():  # the warm-up runs beside the sweep's start-up: wait for it here
        if thread.name == WARM_THREAD:
            thread.join()
    warm = launch(cfg)
    assert [missing for _, missing in warm] == [[], []]  # every module a job needs was there before it started
    assert os.getpid() not in {pid for pid, _ in warm}
    stop_workers()


def test_ctrl_c_while_a_side_by_side_sweep_starts_is_one_line_and_leaves_no_worker(tmp_path: Path) -> None:
    """A terminal's Ctrl-C reaches the whole process group: the parent, still starting the sweep, and the workers
    the warm-up started, still importing."""
    command = [sys.executable, "run.py", "-m", "hydra/launcher=side_by_side", "gripper=two", "object=cube,duck",
               "stage=collect", "collect.num_grasps=8", *tracking_overrides(tmp_path),
               f"hydra.sweep.dir={tmp_path / 'sweep'}"]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=answers_ctrl_c, start_new_session=True)
    pointer = tmp_path / "sweep" / PARENT_FILE  # the parent run is open: the workers are being warmed
    deadline = time.monotonic() + 120
    while not pointer.is_file():
        assert time.monotonic() < deadline and process.poll() is None, "the sweep never opened its parent run"
        time.sleep(0.05)
    workers = [pid for pid in children(process.pid) if alive(pid)]
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    assert workers
    deadline = time.monotonic() + 10  # each is ending by itself, the last ones a moment after the parent
    while any(alive(pid) for pid in workers):
        assert time.monotonic() < deadline, "a worker outlived its sweep"
        time.sleep(0.05)


def test_ctrl_c_while_side_by_side_jobs_collect_says_where_their_grasps_are_and_nothing_else(tmp_path: Path) -> None:
    """Its launcher may end a worker before the job in it says what it kept, so the sweep says it too; nothing of
    the workers is left for Python's resource tracker to warn about (a progress bar's lock was a named semaphore)."""
    command = [sys.executable, "run.py", "-m", "hydra/launcher=side_by_side", "gripper=two", "object=cube,duck",
               "stage=collect", "collect.num_grasps=200", "collect.progress=false", "protocol.hold_duration=0.5",
               "executor.workers=1",
               *tracking_overrides(tmp_path), f"hydra.sweep.dir={tmp_path / 'sweep'}"]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=answers_ctrl_c, start_new_session=True)
    chunks = [tmp_path / "sweep" / job / "chunks" for job in ("0_two-cube", "1_two-duck")]
    deadline = time.monotonic() + 120
    while not all(list((folder / "collect").glob("chunk_*.parquet")) for folder in chunks):
        assert time.monotonic() < deadline and process.poll() is None, "the two jobs never both collected"
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    jobs = {f"interrupted: finished grasps are kept in {folder}; resume with the same command plus "
            "collect.resume=true" for folder in chunks}
    lines = err.splitlines()
    assert lines[-1] == f"interrupted{SWEEP_KEPT}" and set(lines[:-1]) <= jobs, err

"""How a sweep's jobs start on this machine under Hydra's joblib launcher (hydra/launcher=side_by_side, joblib).

`jobs_at_once` tells each job how many run beside it, so its `auto` workers take its share of the cores.
`WarmWorkers`, a Hydra callback (conf/hydra/callbacks/warm_workers.yaml), starts the launcher's worker processes as
the sweep starts and has each import what a job runs on (the stages, scikit-learn, MLflow's store, skops), while the
launching process still creates the MLflow store and composes the jobs. Without it that start-up ran alone, one
core idle, and the workers began their imports only after it. The launcher then runs its jobs in those same
workers: joblib reuses a pool started with the same arguments.
"""

from __future__ import annotations

import importlib
import logging
import math
import threading
from typing import Any

from hydra.experimental.callback import Callback
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from graspexp.core.adapters import BASIC_SWEEPER, joblib_parallel_arguments
from graspexp.core.settings import cores

log = logging.getLogger("graspexp")

# What a job imports before its first trial or at its first model save, in the order it does.
JOB_MODULES = ("graspexp.stages", "graspexp.tracking.sweep", "mlflow.store.tracking.sqlalchemy_store",
               "mlflow.sklearn", "skops.io")
WARM_THREAD = "graspexp-warm-workers"


def _joblib(hydra_cfg: DictConfig) -> bool:
    """A multirun that Hydra's joblib launcher (or one derived from it) runs on this machine."""
    if hydra_cfg.mode != RunMode.MULTIRUN:
        return False
    from hydra.utils import get_class
    from hydra_plugins.hydra_joblib_launcher.joblib_launcher import JoblibLauncher

    target = hydra_cfg.launcher.get("_target_")
    return target is not None and issubclass(get_class(str(target)), JoblibLauncher)


def jobs_at_once(hydra_cfg: DictConfig) -> int:
    """How many jobs of this sweep run side by side on this machine: the joblib launcher's `n_jobs` (negative
    counts back from the cores, as joblib's do: -1 is one per core); 1 for a single run and launchers that run
    one job at a time here (basic) or each on its own allocation (submitit's)."""
    if not _joblib(hydra_cfg):
        return 1
    n_jobs = int(hydra_cfg.launcher.get("n_jobs") or 1)
    return n_jobs if n_jobs > 0 else max(1, cores() + 1 + n_jobs)


def parallel_arguments(launcher: DictConfig) -> dict[str, Any]:
    """The arguments the joblib launcher gives `joblib.Parallel` for this launcher config (as its `launch` does),
    so a pool started with them is the one it reuses."""
    arguments = {key: value for key, value in OmegaConf.to_container(launcher, resolve=True).items()
                 if key != "_target_"}
    return joblib_parallel_arguments({**arguments, "backend": "loky"})


def sweep_size(config: DictConfig) -> int | None:
    """The number of jobs the basic sweeper makes of this multirun: every combination of its swept values (None
    under another sweeper)."""
    from graspexp.tracking.sweep import sweep_overrides

    if config.hydra.sweeper.get("_target_") != BASIC_SWEEPER:
        return None
    return math.prod(len(list(o.sweep_string_iterator())) for o in sweep_overrides(config) if o.is_sweep_override())


class WarmWorkers(Callback):
    """Start a joblib sweep's workers, each importing JOB_MODULES, beside the launching process's own start-up."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        if not _joblib(config.hydra):
            return
        from joblib import effective_n_jobs

        arguments = parallel_arguments(config.hydra.launcher)
        workers, size = effective_n_jobs(arguments.get("n_jobs")), sweep_size(config)
        workers = workers if size is None else min(workers, size)
        if workers > 0:  # a thread: the callback returns at once, and the store is created meanwhile
            threading.Thread(target=_warm, args=(arguments, workers), name=WARM_THREAD,
                             daemon=True).start()


def _warm(arguments: dict[str, Any], workers: int) -> None:
    from joblib import Parallel, delayed

    try:
        Parallel(**arguments)(delayed(import_job_modules)() for _ in range(workers))
    except (Exception, KeyboardInterrupt):  # noqa: BLE001 - only a head start; Ctrl-C is the sweep's to answer
        log.debug("could not warm the sweep's workers", exc_info=True)


def import_job_modules() -> None:
    """Import JOB_MODULES in this process (a warm-up task)."""
    try:
        for name in JOB_MODULES:
            importlib.import_module(name)
    except KeyboardInterrupt:  # Ctrl-C reaches the workers too: the sweep answers it, this one stays quiet
        pass

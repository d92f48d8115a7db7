"""The private parts of libraries graspexp relies on where they offer no public way, each behind one function here,
so a library's change breaks one place: tests/test_adapters.py fails when one of them changes. Each library is
imported inside its function: this module is at the bottom of the package and loads none of them itself.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from concurrent.futures import ProcessPoolExecutor

# The basic sweeper's class, as a multirun's config names it (hydra.sweeper._target_): Hydra keeps it in a private
# package and offers no public name to test a sweeper against.
BASIC_SWEEPER = "hydra._internal.core_plugins.basic_sweeper.BasicSweeper"


def stop_pool_workers(pool: ProcessPoolExecutor) -> None:
    """Shut a process pool down now, its busy workers terminated. Python 3.14's `terminate_workers` is the public
    way; before it, the pool's process table is the only one."""
    if hasattr(pool, "terminate_workers"):
        pool.terminate_workers()
    else:
        for process in list((pool._processes or {}).values()):
            if process.is_alive():
                process.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


def joblib_parallel_arguments(arguments: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments Hydra's joblib launcher gives `joblib.Parallel` for a launcher config's values (its own,
    private, translation), so a pool started with them is the one the launcher reuses."""
    from hydra_plugins.hydra_joblib_launcher._core import process_joblib_cfg

    arguments = dict(arguments)
    process_joblib_cfg(arguments)
    return arguments


def check_estimator_parameters(estimator: Any) -> None:
    """scikit-learn's own check of an estimator's parameter values, without fitting it (its public check runs at
    `fit`): raises its InvalidParameterError (a ValueError and a TypeError) naming the first bad one."""
    estimator._validate_params()

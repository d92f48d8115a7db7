"""The private parts of libraries behind graspexp.core.adapters still do what graspexp relies on: each test fails when
its library changes the private thing, so the change is met here and not in a user's run."""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor

import pytest
from hydra.core.config_store import ConfigStore
from hydra.utils import get_class
from joblib import Parallel
from omegaconf import OmegaConf
from sklearn.ensemble import RandomForestClassifier

from conftest import CONF, compose_config
from graspexp.core.adapters import (
    BASIC_SWEEPER,
    check_estimator_parameters,
    joblib_parallel_arguments,
    stop_pool_workers,
)


def test_a_pool_with_a_busy_worker_stops_at_once() -> None:
    pool = ProcessPoolExecutor(1)
    pool.submit(time.sleep, 60)
    time.sleep(0.5)  # its worker has started and is sleeping
    workers = [] if hasattr(pool, "terminate_workers") else list(pool._processes.values())
    started = time.perf_counter()
    stop_pool_workers(pool)
    assert time.perf_counter() - started < 10
    assert all(not worker.is_alive() for worker in workers)


def test_the_joblib_launchers_arguments_make_a_parallel_of_its_jobs() -> None:
    launcher = OmegaConf.to_container(OmegaConf.load(CONF / "hydra" / "launcher" / "side_by_side.yaml"), resolve=True)
    values = {key: value for key, value in launcher.items() if key not in ("_target_", "defaults")}
    arguments = joblib_parallel_arguments({**values, "backend": "loky"})
    assert Parallel(**arguments).n_jobs == values["n_jobs"]


def test_the_basic_sweeper_is_the_class_a_multirun_names() -> None:
    compose_config()  # Hydra's own configs stored
    assert ConfigStore.instance().load("hydra/sweeper/basic.yaml").node._target_ == BASIC_SWEEPER
    assert get_class(BASIC_SWEEPER).__name__ == "BasicSweeper"


def test_scikit_learns_parameter_check_names_a_bad_value_without_fitting() -> None:
    check_estimator_parameters(RandomForestClassifier(n_estimators=10))
    with pytest.raises((ValueError, TypeError), match="n_estimators"):
        check_estimator_parameters(RandomForestClassifier(n_estimators=-3))

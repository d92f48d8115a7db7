"""What runs inside a collection worker process. Every spawned worker imports this module (and the script
that started it) before its first trial, so it stays light: the simulator, not pandas, Hydra or MLflow."""

from __future__ import annotations

import signal
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from threadpoolctl import threadpool_limits

from graspexp.sim.simulator import SceneSpec, Simulator

if TYPE_CHECKING:
    from multiprocessing.synchronize import Event

Task = Callable[[Simulator, list[int]], list[dict[str, Any]]]  # a chunk of grasp ids -> its rows

_simulator: Simulator | None = None


def init_worker(spec: SceneSpec, ready: Event) -> None:
    """One simulator per worker process, built once and reused for every chunk it is given; `ready` is set
    once it is built, so the parent tells a pool that never started from one whose trials kill workers.

    Each worker is one simulation thread (numpy/BLAS pools would only oversubscribe the cores), and
    leaves Ctrl-C to the parent, which stops the pool and keeps what has finished.
    """
    global _simulator
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threadpool_limits(1)
    _simulator = Simulator(spec)
    ready.set()


def run_chunk(task: Task, ids: list[int]) -> list[dict[str, Any]]:
    return task(_simulator, ids)


def collect_task(simulator: Simulator, ids: list[int], stream: int) -> list[dict[str, Any]]:
    return list(simulator.run(ids, stream))

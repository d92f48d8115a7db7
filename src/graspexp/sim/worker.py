"""What runs inside a collection worker process. Every spawned worker imports this module (and the script
that started it) before its first trial, so it stays light: the simulator, not pandas, Hydra or MLflow."""

from __future__ import annotations

import signal
from collections import OrderedDict
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from threadpoolctl import threadpool_limits

from graspexp.sim.simulator import SceneSpec, Simulator

if TYPE_CHECKING:
    from multiprocessing.synchronize import Event

Task = Callable[[Simulator, list[int]], list[dict[str, Any]]]  # a chunk of grasp ids -> its rows

WORLDS = 3  # the scenes' worlds a worker keeps: a set's chunks come object by object, so a few suffice
_specs: list[SceneSpec] = []
_simulators: OrderedDict[int, Simulator] = OrderedDict()


def init_worker(specs: list[SceneSpec], ready: Event) -> None:
    """The scenes a pool's chunks are of; the first one's simulator is built now, the others on their first
    chunk, the least recently used closed beyond WORLDS. `ready` is set once the first is built, so the parent
    tells a pool that never started from one whose trials kill workers.

    Each worker is one simulation thread (numpy/BLAS pools would only oversubscribe the cores), and
    leaves Ctrl-C to the parent, which stops the pool and keeps what has finished.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threadpool_limits(1)
    _specs[:] = specs
    _simulator(0)
    ready.set()


def _simulator(index: int) -> Simulator:
    if index not in _simulators:
        _simulators[index] = Simulator(_specs[index])
        while len(_simulators) > WORLDS:
            _simulators.popitem(last=False)[1].close()
    _simulators.move_to_end(index)
    return _simulators[index]


def run_chunk(task: Task, index: int, ids: list[int]) -> list[dict[str, Any]]:
    return task(_simulator(index), ids)


def collect_task(simulator: Simulator, ids: list[int], stream: int) -> list[dict[str, Any]]:
    return list(simulator.run(ids, stream))

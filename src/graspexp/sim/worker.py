"""What runs inside a collection worker (a pool's spawned process, or a Ray actor's). Every spawned worker imports
this module (and the script that started it) before its first trial, so it stays light: the simulator, not pandas,
Hydra or MLflow."""

from __future__ import annotations

import resource
import signal
from collections import OrderedDict
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from threadpoolctl import threadpool_limits

from graspexp.sim.simulator import SceneSpec, Simulator

if TYPE_CHECKING:
    from multiprocessing.synchronize import Event

Task = Callable[[Simulator, list[int]], list[dict[str, Any]]]  # a chunk of grasp ids -> its rows

_specs: list[SceneSpec] = []
_simulators: OrderedDict[int, Simulator] = OrderedDict()
_worlds = 3  # the scenes' worlds this worker keeps (executor.worlds): a set's chunks come object by object


def prepare(specs: list[SceneSpec], worlds: int) -> None:
    """The scenes this worker's chunks are of, each simulator built on its first chunk and the least recently used
    closed beyond `worlds`, so a worker's memory is bounded by the worlds it keeps. One simulation thread: numpy/BLAS
    pools would only oversubscribe the cores."""
    global _worlds
    threadpool_limits(1)
    while _simulators:
        _simulators.popitem()[1].close()
    _specs[:] = specs
    _worlds = worlds


def init_worker(specs: list[SceneSpec], worlds: int, ready: Event) -> None:
    """A pool worker: prepared, its first scene built now and `ready` set, so the parent tells a pool that never
    started from one whose trials kill workers. It leaves Ctrl-C to the parent, which stops the pool and keeps what
    has finished."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    prepare(specs, worlds)
    _simulator(0)
    ready.set()


def _simulator(index: int) -> Simulator:
    if index not in _simulators:
        _simulators[index] = Simulator(_specs[index])
        while len(_simulators) > _worlds:
            _simulators.popitem(last=False)[1].close()
    _simulators.move_to_end(index)
    return _simulators[index]


def run_chunk(task: Task, index: int, ids: list[int]) -> tuple[list[dict[str, Any]], int]:
    """A chunk's rows, and this worker's peak resident memory so far (KiB), which the driver reports."""
    rows = task(_simulator(index), ids)
    return rows, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def collect_task(simulator: Simulator, ids: list[int], stream: int) -> list[dict[str, Any]]:
    return list(simulator.run(ids, stream))

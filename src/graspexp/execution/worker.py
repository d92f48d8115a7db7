"""What runs inside a collection worker (a pool's spawned process, or a Ray actor's). Every spawned worker imports
this module (and the script that started it) before its first trial, so it stays light: the simulator, not pandas,
Hydra or MLflow."""

from __future__ import annotations

import os
import resource
import signal
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from threadpoolctl import threadpool_limits

from graspexp.core.registry import import_plugins
from graspexp.sim.simulator import SceneSpec, Simulator

if TYPE_CHECKING:
    from multiprocessing.synchronize import Event

Task = Callable[[Simulator, list[int]], list[dict[str, Any]]]  # a chunk of grasp ids -> its rows

_specs: list[SceneSpec] = []
_simulators: OrderedDict[int, Simulator] = OrderedDict()
PARENT_CHECK_S = 1.0  # how often a pool worker looks whether the job that started it is still there
_worlds = 3  # the scenes' worlds this worker keeps (executor.worlds): a library's chunks come object by object


def prepare(specs: list[SceneSpec], worlds: int) -> None:
    """The scenes this worker's chunks are of, each simulator built on its first chunk and the least recently used
    closed beyond `worlds`, so a worker's memory is bounded by the worlds it keeps. One simulation thread: numpy/BLAS
    pools would only oversubscribe the cores."""
    global _worlds
    threadpool_limits(1)
    import_plugins([plugin for spec in specs for plugin in spec.plugins])  # a researcher's own types, as the job's
    while _simulators:
        _simulators.popitem()[1].close()
    _specs[:] = specs
    _worlds = worlds


def init_worker(specs: list[SceneSpec], worlds: int, ready: Event) -> None:
    """A pool worker: prepared, its first scene built now and `ready` set, so the parent tells a pool that never
    started from one whose trials kill workers. It leaves Ctrl-C to the parent, which stops the pool and keeps what
    has finished, and ends itself when the parent is gone (killed, say, by the OOM killer): an orphaned worker
    would otherwise wait on its queue for ever, holding its worlds' memory."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_end_with, args=(os.getppid(),), daemon=True).start()
    prepare(specs, worlds)
    _simulator(0)
    ready.set()


def _end_with(parent: int) -> None:
    """Exit this process once `parent` is no longer its parent (it died and the process was handed to init)."""
    while os.getppid() == parent:
        time.sleep(PARENT_CHECK_S)
    os._exit(1)


def _simulator(index: int) -> Simulator:
    if index not in _simulators:
        _simulators[index] = _specs[index].simulator()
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

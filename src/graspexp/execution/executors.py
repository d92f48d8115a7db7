"""How a collection's chunks run: in this process (`executor=local`), in a local process pool (`processes`, the
default) or on a Ray cluster (`ray`, graspexp.execution.ray_cluster). An executor only runs the chunks its
ChunkQueue hands it, as they come, and tells the queue which it lost with their worker: the queue's one retry policy
decides what runs again. The driver above every executor (graspexp.execution.driver) keeps the chunk store, resume,
the `failed` rows, the fault when most grasps fail, the progress bar and Ctrl-C. Each grasp is drawn from (seed,
stream, grasp id) and each trial restores its world, so the dataset is bit-identical whichever executor runs it,
with any number of workers and any chunk size.
"""

from __future__ import annotations

import copy
import logging
import multiprocessing as mp
import resource
import threading
from collections.abc import Callable, Collection, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from multiprocessing.context import SpawnContext
from typing import Annotated, Any, ClassVar, Literal

from graspexp.core.adapters import stop_pool_workers
from graspexp.core.errors import ConfigError, WorkerFault
from graspexp.core.settings import PROCESSES, Spec, cores, process_count
from graspexp.execution.registries import EXECUTORS
from graspexp.execution.worker import Task, init_worker, run_chunk
from graspexp.sim.simulator import SceneSpec, Simulator

log = logging.getLogger("graspexp")

Chunk = tuple[int, list[int]]  # (the part it belongs to, its grasp ids)
STOP_POLL_S = 0.2  # s between looks at a background run's stop event while its pool's chunks run


def stopped(stop: threading.Event | None) -> bool:
    """Whether a run given `stop` (None: a run nothing stops) has been told to end."""
    return stop is not None and stop.is_set()


@dataclass(frozen=True)
class Finished:
    """A chunk done: its rows (None: its worker died on it twice, so nothing was measured), the peak resident memory
    of the worker that ran it (KiB) and the node it ran on."""

    index: int
    ids: list[int]
    rows: list[dict[str, Any]] | None
    peak_kb: int = 0
    node: str = "local"


class ChunkQueue:
    """The chunks still to run, handed out in order, and the one retry policy of every executor: a chunk lost with
    its worker runs once more, next; lost again, it is given up, and the executor yields it with no rows (the driver
    records its grasps `failed`)."""

    def __init__(self, chunks: list[Chunk]) -> None:
        self._pending = list(chunks)
        self._losses: dict[tuple[int, int], int] = {}

    def __bool__(self) -> bool:
        return bool(self._pending)

    def take(self, held: Collection[int] = (), window: int = 1) -> Chunk:
        """The next chunk: the first of the next `window` that belongs to a part in `held` (whose world the worker
        keeps), else the first."""
        for position, (index, _) in enumerate(self._pending[:window]):
            if index in held:
                return self._pending.pop(position)
        return self._pending.pop(0)

    def put_back(self, chunks: Iterable[Chunk]) -> None:
        """Chunks that never reached a worker that ran (a pool that did not start): next, and not counted lost."""
        self._pending[:0] = list(chunks)

    def lost(self, chunk: Chunk) -> Finished | None:
        """A chunk lost with its worker: queued again, or, lost a second time, the Finished that gives it up."""
        index, ids = chunk
        key = (index, ids[0])
        self._losses[key] = self._losses.get(key, 0) + 1
        if self._losses[key] >= 2:
            log.error("grasps %d-%d failed twice (worker died); recorded as failed", ids[0], ids[-1])
            return Finished(index, ids, None)
        log.warning("a worker died; retrying grasps %d-%d once", ids[0], ids[-1])
        self._pending.insert(0, chunk)
        return None


@dataclass
class Tally:
    """What an executor ran for a job, for its log and MLflow: grasps simulated, the seconds they took, the most
    memory one worker held and the nodes the workers ran on."""

    grasps: int = 0
    seconds: float = 0.0
    peak_kb: int = 0
    nodes: set[str] = field(default_factory=set)

    def add(self, finished: Finished) -> None:
        self.grasps += len(finished.ids) if finished.rows is not None else 0
        self.peak_kb = max(self.peak_kb, finished.peak_kb)
        self.nodes.add(finished.node)


@dataclass(frozen=True, kw_only=True)
class ExecutorParameters:
    """What every executor takes."""

    chunk_size: Annotated[int, Spec("grasps per chunk: the unit of work handed to a worker and written as one file "
                                    "(a crash loses at most the chunks in flight); the dataset is the same for any",
                                    ge=1)] = 10
    workers: Annotated[int | Literal["auto"], Spec(
        "how many chunks run at once: processes (at most this machine's cores) or Ray actors (at most the cluster's "
        "CPUs), or auto, one per core or CPU (a job's share of this machine's cores when sweep jobs run side by "
        "side); 1 runs the trials in this process, and executor=local only so; the dataset is the same for any "
        "count", ge=1, allowed=f"an integer of at least 1 (at most this machine's {cores()} cores for "
                               "executor=processes, the cluster's CPUs for executor=ray) or 'auto'")] = "auto"
    worlds: Annotated[int, Spec("the scenes' simulators a worker keeps built: a library's chunks come object by "
                                "object, so a few suffice; each costs memory", ge=1)] = 3


class Executor:
    """Runs the chunks a ChunkQueue hands it through a task and yields each as it finishes, in any order."""

    Parameters: ClassVar[type[ExecutorParameters]] = ExecutorParameters

    def __init__(self, **parameters: Any) -> None:
        self.parameters = self.Parameters(**parameters)
        self.tally = Tally()

    @property
    def name(self) -> str:
        return next(name for name in EXECUTORS.names() if EXECUTORS.get(name) is type(self))

    @property
    def chunk_size(self) -> int:
        return self.parameters.chunk_size

    @property
    def workers(self) -> int:
        return 1

    def run(self, specs: list[SceneSpec], task: Task, queue: ChunkQueue, stop: threading.Event | None = None,
            local: Sequence[Callable[[], Simulator]] | None = None) -> Iterator[Finished]:
        """`stop`, once set, ends the run early (a run in a background thread, which no Ctrl-C reaches): a pool's
        chunks in flight are abandoned with its workers, others end with the chunk running. `local`: how each
        part's simulator is made in this process, for trials run here (else from its spec)."""
        raise NotImplementedError

    def fresh(self) -> Executor:
        """What runs trials that must not share a process with the job's own simulators (the label audit's
        re-executions): this executor, unless it runs in this process."""
        return self

    @property
    def beside(self) -> bool:
        """Whether a collection can run in a background thread while this process does other work: its trials
        run in processes of their own on this machine, and the thread only hands them chunks."""
        return False

    @contextmanager
    def keeping(self) -> Iterator[None]:
        """While open, workers that finished a run may run the next one of the same scenes (a job's collection,
        then its fresh grasps), instead of new ones starting. Nothing to keep here."""
        yield

    def metrics(self) -> dict[str, float]:
        """The tally as MLflow metrics: workers, nodes, grasps per second, peak MB per worker."""
        found = {"executor_workers": float(self.workers), "executor_nodes": float(len(self.tally.nodes) or 1)}
        if self.tally.grasps and self.tally.seconds > 0:
            found["grasps_per_s"] = self.tally.grasps / self.tally.seconds
        if self.tally.peak_kb:
            found["worker_peak_mb"] = self.tally.peak_kb / 1024
        return found


@EXECUTORS.register("local")
class LocalExecutor(Executor):
    """Every trial in this process, one scene's world at a time: no start-up, nothing to lose to a dying worker."""

    def __init__(self, **parameters: Any) -> None:
        super().__init__(**parameters)
        if self.parameters.workers not in (1, "auto"):
            raise ConfigError("executor.workers", self.parameters.workers,
                              "1 or auto, both one: executor=local runs every trial in this process "
                              "(executor=processes or executor=ray run more)")

    def run(self, specs: list[SceneSpec], task: Task, queue: ChunkQueue, stop: threading.Event | None = None,
            local: Sequence[Callable[[], Simulator]] | None = None) -> Iterator[Finished]:
        return in_process(local or [partial(Simulator, spec) for spec in specs], task, queue, stop)

    def fresh(self) -> Executor:
        return ProcessExecutor(workers=1, chunk_size=self.chunk_size).spawning()


def in_process(simulators: Sequence[Callable[[], Simulator]], task: Task, queue: ChunkQueue,
               stop: threading.Event | None = None) -> Iterator[Finished]:
    """The chunks in order, in this process: one scene's world at a time (the chunks come part by part), each
    simulator made by its part's entry of `simulators`."""
    current: tuple[int, Simulator] | None = None
    try:
        while queue and not stopped(stop):
            index, chunk = queue.take()
            if current is None or current[0] != index:
                if current is not None:
                    current[1].close()
                current = (index, simulators[index]())
            rows = task(current[1], chunk)
            yield Finished(index, chunk, rows, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    finally:
        if current is not None:
            current[1].close()


@EXECUTORS.register("processes")
class ProcessExecutor(Executor):
    """A pool of spawned processes on this machine, at most `workers` chunks in flight so a dying worker takes few
    with it; with one worker the trials run in this process (a pool of one only costs its start-up)."""

    def __init__(self, **parameters: Any) -> None:
        super().__init__(**parameters)
        workers = self.parameters.workers
        if workers != "auto" and workers > cores():
            raise ConfigError("executor.workers", workers, PROCESSES)
        self._spawn_one = False
        self._keeper: _Keeper | None = None

    @property
    def workers(self) -> int:
        return process_count(self.parameters.workers)

    def _unkept(self) -> ProcessExecutor:
        """This executor, never keeping its pool (the audit's re-executions: never in a pool that ran the job's
        trials)."""
        unkept = copy.copy(self)
        unkept._keeper = None
        return unkept

    def spawning(self) -> ProcessExecutor:
        """This pool, spawned even for one worker, and never kept."""
        spawned = self._unkept()
        spawned._spawn_one, spawned.tally = True, Tally()
        return spawned

    def fresh(self) -> Executor:
        return self._unkept() if self.workers > 1 else self.spawning()

    @contextmanager
    def keeping(self) -> Iterator[None]:
        self._keeper = _Keeper()
        try:
            yield
        finally:
            keeper, self._keeper = self._keeper, None
            keeper.close()

    @property
    def beside(self) -> bool:
        return self.workers > 1 or self._spawn_one

    def run(self, specs: list[SceneSpec], task: Task, queue: ChunkQueue, stop: threading.Event | None = None,
            local: Sequence[Callable[[], Simulator]] | None = None) -> Iterator[Finished]:
        if self.workers <= 1 and not self._spawn_one:
            return in_process(local or [partial(Simulator, spec) for spec in specs], task, queue, stop)
        return _in_pool(specs, task, queue, self.workers, self.parameters.worlds, stop, self._keeper)


def spawn_context() -> SpawnContext:
    """The context every pool's processes start in, in any parent: run.py, a joblib worker, a notebook. A child is
    told its parent's global start method, and a joblib (loky) worker's is `loky`, which a fresh interpreter does not
    know: its children would die before their first line. Such a process takes `spawn` as its own global method
    first (it starts its children no other way)."""
    if mp.get_start_method(allow_none=True) not in (None, *mp.get_all_start_methods()):
        mp.set_start_method("spawn", force=True)
    return mp.get_context("spawn")


@dataclass
class _Kept:
    specs: list[SceneSpec]
    workers: int
    pool: ProcessPoolExecutor
    ready: Any  # the multiprocessing Event its workers set


class _Keeper:
    """The pool of a run that finished every chunk, for the executor's next run (ProcessExecutor.keeping): taken
    if that one runs the same scenes with as many workers, else stopped. A kept pool whose worker died meanwhile
    breaks on its first chunk, which is then run again, as any chunk lost with its worker."""

    def __init__(self) -> None:
        self._kept: _Kept | None = None

    def take(self, specs: list[SceneSpec], workers: int) -> _Kept | None:
        kept, self._kept = self._kept, None
        if kept is not None and (kept.specs != specs or kept.workers != workers):
            stop_pool_workers(kept.pool)
            return None
        return kept

    def keep(self, kept: _Kept) -> None:
        self.close()
        self._kept = kept

    def close(self) -> None:
        if self._kept is not None:
            stop_pool_workers(self._kept.pool)
            self._kept = None


def _in_pool(specs: list[SceneSpec], task: Task, queue: ChunkQueue, workers: int, worlds: int,
             stop: threading.Event | None = None, keeper: _Keeper | None = None) -> Iterator[Finished]:
    """Chunks through a process pool (the one `keeper` holds for these scenes, else a new one, which it keeps
    if every chunk finishes). A pool that breaks before any worker is ready never ran a chunk: its chunks go back
    to the queue unstruck, and the second such pool in a row is a WorkerFault. Once `stop` is set no pool is started
    and the running one is stopped (its workers ignore SIGINT, and SIGTERM kills them: no fresh pool for that)."""
    unstarted = 0  # pools in a row that broke before a worker was ready
    while queue and not stopped(stop):
        kept = keeper.take(specs, workers) if keeper is not None else None
        if kept is None:
            context = spawn_context()
            ready = context.Event()
            kept = _Kept(specs, workers, ProcessPoolExecutor(workers, mp_context=context, initializer=init_worker,
                                                             initargs=(specs, worlds, ready)), ready)
        pool, ready = kept.pool, kept.ready
        running: dict[Future, Chunk] = {}
        finished_all = False
        try:
            while (queue or running) and not stopped(stop):
                while queue and len(running) < workers:
                    index, chunk = queue.take()
                    running[pool.submit(run_chunk, task, index, chunk)] = (index, chunk)
                finished, _ = wait(running, timeout=None if stop is None else STOP_POLL_S,
                                   return_when=FIRST_COMPLETED)
                for future in finished:
                    owned = running.pop(future)
                    try:
                        rows, peak_kb = future.result()
                    except BrokenProcessPool:
                        running[future] = owned  # lost below, with the others in flight
                        raise
                    yield Finished(*owned, rows, peak_kb)
            finished_all = not queue and not running
        except BrokenProcessPool:
            if not ready.is_set():
                unstarted += 1
                if unstarted == 2:
                    raise WorkerFault("the collection's worker processes could not start: two pools in a row "
                                      "exited before a worker was ready (killed, or their own output above says "
                                      "why); executor.workers=1 runs the grasps in this process") from None
                log.warning("the collection's worker processes exited before starting; trying a fresh pool once")
                queue.put_back(running.values())
                continue
            unstarted = 0
            for chunk in running.values():
                given_up = queue.lost(chunk)
                if given_up is not None:
                    yield given_up
        finally:
            if finished_all and keeper is not None:
                keeper.keep(kept)
            else:
                stop_pool_workers(pool)

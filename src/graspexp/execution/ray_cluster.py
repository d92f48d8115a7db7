"""executor=ray: one collection across many machines. Ray is an optional extra (`pip install -e ".[ray]"`), imported
only when this executor is built, so the package runs without it.

Long-lived actors, one CPU each, hold a few built worlds (graspexp.execution.worker, as a pool worker does); the driver
hands each actor chunks (object, grasp ids), preferring one of an object whose world it holds, at most two in flight
per actor, and writes every chunk as its rows stream back. An actor that dies (its process killed, its node lost)
takes only its chunks in flight: a fresh actor replaces it, wherever the cluster has a free CPU, and those chunks
run once more, then are recorded `failed` (graspexp.execution.executors.ChunkQueue). An actor is recycled after
`recycle_after` chunks, which bounds what PyBullet leaks in a long-lived process (bodies removed keep their
collision shapes).
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any
from urllib.parse import urlsplit

from graspexp.core.errors import ConfigError, WorkerFault, one_line
from graspexp.core.settings import Spec
from graspexp.execution.executors import Chunk, ChunkQueue, Executor, ExecutorParameters, Finished, stopped
from graspexp.execution.registries import EXECUTORS
from graspexp.execution.worker import Task, prepare, run_chunk
from graspexp.sim.simulator import SceneSpec, Simulator

log = logging.getLogger("graspexp")

EXTRA = 'Ray installed: it is an optional extra, pip install -e ".[ray]"'
ADDRESSES = ("null (Ray on this machine: a cluster started here, or a new one), auto (the cluster `ray start` runs "
             "here), host:port of a Ray head, or ray://host:port (Ray Client)")
CONNECT_TIMEOUT = 10.0  # s a head's port may take to answer before the address counts as unreachable
CLIENT_ATTEMPTS = 3  # a Ray Client server that answers but fails to start this client's server: tries in all
CLIENT_RETRY_S = 2.0  # s between them
START_TIMEOUT = 120.0  # s the first actors may take to start (a node importing the simulator for the first time)
IN_FLIGHT = 2  # chunks queued per actor: the next one is there when a chunk ends, and a death costs two at most


@dataclass(frozen=True, kw_only=True)
class RayParameters(ExecutorParameters):
    address: Annotated[str | None, Spec("the Ray cluster to run on", allowed=ADDRESSES)] = None
    recycle_after: Annotated[int, Spec("chunks an actor runs before a fresh one replaces it: bounds what PyBullet "
                                       "leaks in a long-lived process", ge=1)] = 200


def import_ray() -> Any:
    """Ray, or a one-line ConfigError naming the extra that installs it."""
    try:
        import ray
    except ImportError:
        raise ConfigError("executor", "ray", EXTRA) from None
    return ray


_joined: list[str | None] = []  # the address this process's Ray runtime was started with, while it runs


def connect(address: str | None) -> Any:
    """Ray, initialised in this process on `address` (kept for the stages after: connecting costs seconds). An
    address nothing answers at is a ConfigError naming executor.address within CONNECT_TIMEOUT."""
    ray = import_ray()
    if ray.is_initialized():
        if _joined == [address]:
            return ray
        ray.shutdown()
    _probe(address)
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # a collection reports nothing to Ray's servers
    local = {"include_dashboard": False} if address is None else {}  # Ray Client refuses node options
    for attempt in range(CLIENT_ATTEMPTS):
        try:
            ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING, **local)
            break
        except (ConnectionError, TimeoutError) as error:
            ray.shutdown()  # a half-made connection would break the next ray.init of this process
            # A Ray Client server that answers but fails to start this client's server (seen on a freshly started
            # cluster of a busy machine) is tried again; anything else is the address's fault.
            if "Initialization failure from server" not in str(error) or attempt == CLIENT_ATTEMPTS - 1:
                raise ConfigError("executor.address", address, f"{ADDRESSES} ({one_line(error)})") from None
            log.warning("executor.address=%s: the Ray Client server failed to start ours; trying again", address)
            time.sleep(CLIENT_RETRY_S)
    _joined[:] = [address]
    return ray


def _probe(address: str | None) -> None:
    """A head's host:port answers a TCP connection, or the address is a ConfigError now (Ray itself would retry
    for a minute or more). `auto` and null are Ray's to find."""
    if address in (None, "auto"):
        return
    parts = urlsplit(address if "://" in address else f"ray://{address}")
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None:
        raise ConfigError("executor.address", address, ADDRESSES)
    try:
        socket.create_connection((parts.hostname, port), timeout=CONNECT_TIMEOUT).close()
    except OSError as error:
        raise ConfigError("executor.address", address, f"{ADDRESSES}; nothing answers at {parts.hostname}:{port} "
                          f"({error.strerror or error})") from None


class WorldsActor:
    """A Ray actor's state (`ray.remote` makes it one, with one CPU): a few built worlds, like a pool worker's."""

    def __init__(self, specs: list[SceneSpec], worlds: int, cwd: str) -> None:
        import ray

        if os.path.isdir(cwd):  # the driver's directory, on a shared file system: relative asset paths resolve alike
            os.chdir(cwd)
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's: it kills the actors
        prepare(specs, worlds)
        self.node = ray.get_runtime_context().get_node_id()

    def ready(self) -> str:
        return self.node

    def run(self, task: Task, index: int, ids: list[int]) -> tuple[list[dict[str, Any]], int, str]:
        rows, peak_kb = run_chunk(task, index, ids)
        return rows, peak_kb, self.node


@dataclass
class _Actor:
    handle: Any
    assigned: int = 0  # chunks handed to it so far
    running: int = 0
    held: deque[int] = field(default_factory=deque)  # the parts whose worlds it holds, most recent last


@EXECUTORS.register("ray")
class RayExecutor(Executor):
    """Chunks on a Ray cluster: this machine's (started for the job when no cluster runs here), or one joined by
    address."""

    Parameters = RayParameters

    def __init__(self, **parameters: Any) -> None:
        super().__init__(**parameters)
        import_ray()  # not installed: a ConfigError before anything is simulated
        self._workers: int | None = None

    @property
    def workers(self) -> int:
        return self._workers or 1

    def run(self, specs: list[SceneSpec], task: Task, queue: ChunkQueue, stop: threading.Event | None = None,
            local: Sequence[Callable[[], Simulator]] | None = None) -> Iterator[Finished]:
        if not queue:
            return
        p = self.parameters
        ray = connect(p.address)
        self._workers = _actor_count(ray, p.workers)
        remote = ray.remote(num_cpus=1, max_restarts=0)(WorldsActor)
        shared = ray.put(specs)

        def started() -> _Actor:
            return _Actor(remote.remote(shared, p.worlds, os.getcwd()))

        actors = [started() for _ in range(self._workers)]
        try:
            nodes = ray.get([actor.handle.ready.remote() for actor in actors], timeout=START_TIMEOUT)
        except (ray.exceptions.RayActorError, ray.exceptions.GetTimeoutError) as error:
            for actor in actors:
                ray.kill(actor.handle)
            raise WorkerFault(f"the Ray workers could not start within {START_TIMEOUT:.0f} s "
                              f"({type(error).__name__}); executor=processes runs the grasps on this machine") from None
        log.info("Ray: %d workers, nodes: %d", len(actors), len(set(nodes)))
        running: dict[Any, tuple[_Actor, Chunk]] = {}
        try:
            while (queue or running) and not stopped(stop):
                for depth in range(1, IN_FLIGHT + 1):  # breadth first: every actor busy before any queues a second
                    for actor in actors:
                        if queue and actor.running < depth and actor.assigned < p.recycle_after:
                            chunk = queue.take(actor.held, 4 * len(actors))
                            running[actor.handle.run.remote(task, *chunk)] = (actor, chunk)
                            actor.assigned, actor.running = actor.assigned + 1, actor.running + 1
                            _hold(actor.held, chunk[0], p.worlds)
                (ref,), _ = ray.wait(list(running), num_returns=1)
                actor, chunk = running.pop(ref)
                actor.running -= 1
                try:
                    rows, peak_kb, node = ray.get(ref)
                except ray.exceptions.RayActorError:
                    lost = [chunk]
                    for key in [key for key, (owner, _) in running.items() if owner is actor]:
                        lost.append(running.pop(key)[1])
                    for lost_chunk in lost:
                        given_up = queue.lost(lost_chunk)
                        if given_up is not None:
                            yield given_up
                    actors.remove(actor)
                    if len(actors) < int(ray.cluster_resources().get("CPU", 0)):  # its node may be gone too
                        actors.append(started())
                    log.warning("a Ray worker died with %d chunks in flight; %d workers go on", len(lost),
                                len(actors))
                    if not actors and queue:
                        raise WorkerFault("every Ray worker was lost and the cluster has no CPU left for another; "
                                          "the finished grasps are kept") from None
                    continue
                except ray.exceptions.RayTaskError as error:  # the task's own exception, raised as itself
                    raise error.cause from None
                yield Finished(*chunk, rows, peak_kb, node)
                if actor.assigned >= p.recycle_after and actor.running == 0:
                    ray.kill(actor.handle)
                    actors[actors.index(actor)] = started()
        finally:
            for actor in actors:
                ray.kill(actor.handle)


def _actor_count(ray: Any, workers: int | str) -> int:
    cpus = int(ray.cluster_resources().get("CPU", 0))
    if workers == "auto":
        return max(1, cpus)
    if int(workers) > cpus:
        raise ConfigError("executor.workers", workers, f"at most the cluster's {cpus} CPUs, or 'auto'")
    return int(workers)


def _hold(held: deque[int], index: int, worlds: int) -> None:
    if index in held:
        held.remove(index)
    held.append(index)
    while len(held) > worlds:
        held.popleft()

"""Running grasp trials at scale: worker processes, chunked crash-safe results, resume, retries.

Grasp ids are cut into chunks; each finished chunk is written at once (a temp file, then a rename),
so an interrupted collection loses at most the chunks in flight, and a re-run in the same folder
only simulates the ids that are missing (and those recorded `failed`). A worker process that dies has
its chunks retried once in a fresh pool; a chunk that fails twice is recorded as `failed` rows and the
run goes on, unless most grasps end that way: then the collection is a WorkerFault, as it is when two
pools in a row never get a worker ready (no grasp is recorded `failed` for a pool that never ran one).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import multiprocessing as mp
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from functools import partial
from multiprocessing.context import SpawnContext, SpawnProcess
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from graspexp.core.errors import ConfigError, DiskFault, WorkerFault
from graspexp.core.files import atomic_write
from graspexp.dataset import GraspOutcome
from graspexp.sim.simulator import SceneSpec, Simulator
from graspexp.sim.worker import Task, collect_task, init_worker, run_chunk

log = logging.getLogger("graspexp")

CHUNK_SIZE = 10


@dataclass(frozen=True)
class Pool:
    """How a collection runs its trials: `workers` processes (1: in this process) and a progress bar or not."""

    workers: int = 1
    progress: bool = False

def fingerprint(spec: SceneSpec, task: str) -> str:
    """Identifies what a chunk folder holds: the scene, the seed and the task; any change makes a new one."""
    text = json.dumps({"spec": dataclasses.asdict(spec), "task": task}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _manifest_fingerprint(folder: Path) -> str | None:
    """The fingerprint a chunk folder's manifest records; None without a manifest."""
    manifest = folder / "manifest.json"
    return json.loads(manifest.read_text()).get("fingerprint") if manifest.exists() else None


class ChunkStore:
    """Finished chunks of one collection: `chunk_<first id>.parquet` files beside a manifest."""

    def __init__(self, folder: Path, fingerprint: str) -> None:
        self.folder = folder
        self.fingerprint = fingerprint
        try:
            folder.mkdir(parents=True, exist_ok=True)
            found = _manifest_fingerprint(folder)
            if found is None:
                record = json.dumps({"fingerprint": fingerprint})
                atomic_write(folder / "manifest.json", lambda tmp: tmp.write_text(record))
            elif found != fingerprint:
                raise ConfigError("hydra.run.dir", str(folder.parent.parent),
                                  "a fresh run directory, or one whose chunks came from this same config",
                                  "these chunks were collected with another config; choose another directory")
        except OSError as error:
            raise DiskFault(f"cannot write chunks into {folder} ({error.strerror})") from error

    def files(self) -> list[Path]:
        return sorted(self.folder.glob("chunk_*.parquet"))

    def forget_failed(self) -> int:
        """Remove the chunks recorded `failed` (a worker died on them twice: nothing was measured), so they
        are run again; returns how many grasps they held. Such a chunk holds nothing else."""
        forgotten = 0
        for path in self.files():
            outcome = pd.read_parquet(path)
            if "outcome" in outcome and (outcome["outcome"] == GraspOutcome.FAILED.value).all():
                forgotten += len(outcome)
                path.unlink()
        return forgotten

    def done_ids(self) -> set[int]:
        return {int(i) for path in self.files() for i in pd.read_parquet(path, columns=["grasp_id"])["grasp_id"]}

    def write(self, rows: list[dict[str, Any]]) -> None:
        frame = pd.DataFrame(rows)
        atomic_write(self.folder / f"chunk_{int(frame['grasp_id'].min()):07d}.parquet",
                     lambda tmp: frame.to_parquet(tmp, index=False))

    def frame(self) -> pd.DataFrame:
        return pd.concat([pd.read_parquet(path) for path in self.files()], ignore_index=True).sort_values(
            "grasp_id", ignore_index=True)

    def adopt(self, other: Path) -> int:
        """Copy finished chunks from an earlier run's folder with the same fingerprint; returns how many."""
        if _manifest_fingerprint(other) not in (None, self.fingerprint):
            raise ConfigError("collect.resume", str(other.parent.parent), "the run directory of an earlier "
                              "collection with this config", "its chunks were collected with another config")
        copied, done = 0, self.done_ids()
        for path in sorted(other.glob("chunk_*.parquet")):
            ids = set(pd.read_parquet(path, columns=["grasp_id"])["grasp_id"].astype(int))
            if ids & done:  # chunks of active rounds hold scattered ids: never hold an id twice
                continue
            atomic_write(self.folder / path.name, lambda tmp, source=path: tmp.write_bytes(source.read_bytes()))
            copied, done = copied + 1, done | ids
        return copied


def find_resumable(roots: list[Path], store: ChunkStore) -> Path | None:
    """The most recent other chunk folder under `roots` collected with the same fingerprint."""
    matches = []
    for root in roots:
        for manifest in root.glob(f"**/chunks/{store.folder.name}/manifest.json"):
            if _manifest_fingerprint(manifest.parent) == store.fingerprint and \
                    manifest.parent.resolve() != store.folder.resolve():
                matches.append(manifest.parent)
    return max(matches, key=lambda path: path.stat().st_mtime, default=None)


def run_chunked(
    spec: SceneSpec,
    task: Task,
    grasp_ids: list[int],
    store: ChunkStore,
    pool: Pool,
    fresh_processes: bool = False,
) -> pd.DataFrame:
    """Every id's rows, reusing finished chunks in `store` and writing each new chunk as it finishes."""
    forgotten = store.forget_failed()
    if forgotten:
        log.info("running again %d grasps an earlier run recorded as failed", forgotten)
    done = store.done_ids()
    todo = [i for i in grasp_ids if i not in done]
    if len(todo) < len(grasp_ids):
        log.info("resuming: %d of %d grasps already done in %s", len(grasp_ids) - len(todo), len(grasp_ids), store.folder)
    chunks = [todo[i : i + CHUNK_SIZE] for i in range(0, len(todo), CHUNK_SIZE)]
    bar = tqdm(total=len(grasp_ids), initial=len(grasp_ids) - len(todo), desc="grasps", unit="grasp",
               disable=not pool.progress, leave=False)
    with bar:
        results = _in_process(spec, task, chunks) if pool.workers <= 1 and not fresh_processes else \
            _in_pool(spec, task, chunks, pool.workers)
        for rows in results:
            store.write(rows)
            bar.update(len(rows))
    wanted = set(grasp_ids)
    frame = store.frame()
    frame = frame[frame["grasp_id"].isin(wanted)].reset_index(drop=True)
    failed = int((frame["outcome"] == GraspOutcome.FAILED.value).sum()) if "outcome" in frame else 0
    if 2 * failed > len(frame):
        raise WorkerFault(f"{failed} of {len(frame)} grasps could not be run: the worker processes running them "
                          "died twice each (the log names them; the kernel's log says whether it ran out of memory, "
                          "then fewer collect.workers help)")
    return frame


def _in_process(spec: SceneSpec, task: Task, chunks: list[list[int]]) -> Iterator[list[dict[str, Any]]]:
    if not chunks:
        return
    with Simulator(spec) as simulator:
        for chunk in chunks:
            yield task(simulator, chunk)


class _SpawnProcess(SpawnProcess):
    """A spawned process told to use `spawn` itself. A child is told its parent's start method, and a joblib
    (loky) worker's is `loky`, which a fresh interpreter does not know: its children died before their first
    line. The global start method is swapped only while the child is launched, and only when it is foreign."""

    @staticmethod
    def _Popen(process_obj: Any) -> Any:
        parent_method = mp.get_start_method(allow_none=True)
        if parent_method in (None, *mp.get_all_start_methods()):
            return SpawnProcess._Popen(process_obj)
        mp.set_start_method("spawn", force=True)
        try:
            return SpawnProcess._Popen(process_obj)
        finally:
            mp.set_start_method(parent_method, force=True)


class _SpawnContext(SpawnContext):
    Process = _SpawnProcess


SPAWN = _SpawnContext()  # every pool's processes, in any parent: run.py, a joblib worker, a notebook


def _in_pool(spec: SceneSpec, task: Task, chunks: list[list[int]], workers: int) -> Iterator[list[dict[str, Any]]]:
    """Chunks through a process pool, at most `workers` in flight so a dying worker takes few with it.
    A pool that breaks before any worker is ready never ran a chunk: its chunks are not struck, and the
    second such pool in a row is a WorkerFault."""
    pending = list(reversed(chunks))
    strikes: dict[int, int] = {}
    unstarted = 0  # pools in a row that broke before a worker was ready
    while pending:
        ready = SPAWN.Event()
        pool = ProcessPoolExecutor(workers, mp_context=SPAWN, initializer=init_worker, initargs=(spec, ready))
        running: dict[Future, list[int]] = {}
        try:
            while pending or running:
                while pending and len(running) < workers:
                    chunk = pending.pop()
                    running[pool.submit(run_chunk, task, chunk)] = chunk
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in finished:
                    chunk = running.pop(future)
                    try:
                        rows = future.result()
                    except BrokenProcessPool:
                        running[future] = chunk  # struck below, with the others in flight
                        raise
                    yield rows
        except BrokenProcessPool:
            if not ready.is_set():
                unstarted += 1
                if unstarted == 2:
                    raise WorkerFault("the collection's worker processes could not start: two pools in a row "
                                      "exited before a worker was ready (killed, or their own output above says "
                                      "why); collect.workers=1 runs the grasps in this process") from None
                log.warning("the collection's worker processes exited before starting; trying a fresh pool once")
                pending.extend(running.values())
                continue
            unstarted = 0
            for chunk in running.values():
                strikes[chunk[0]] = strikes.get(chunk[0], 0) + 1
                if strikes[chunk[0]] >= 2:
                    log.error("grasps %d-%d failed twice (worker died); recorded as failed", chunk[0], chunk[-1])
                    yield [_failed_row(spec, i) for i in chunk]
                else:
                    log.warning("a worker died; retrying grasps %d-%d once", chunk[0], chunk[-1])
                    pending.append(chunk)
        finally:
            _stop(pool)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Shut the pool down now. The executor has no public way to end busy workers before Python 3.14,
    so on an interrupt they are terminated through its process table."""
    for process in list(getattr(pool, "_processes", {}).values()):
        if process.is_alive():
            process.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


def _failed_row(spec: SceneSpec, grasp_id: int) -> dict[str, Any]:
    return {"grasp_id": grasp_id, "gripper": spec.gripper.get("name"), "object": spec.object.get("name"),
            "success": False, "outcome": GraspOutcome.FAILED.value}


def simulate_grasps(spec: SceneSpec, grasp_ids: list[int], stream: int, store: ChunkStore,
                    pool: Pool = Pool()) -> pd.DataFrame:
    """Dataset rows for `grasp_ids` from `stream`, identical for any number of workers."""
    return run_chunked(spec, partial(collect_task, stream=stream), grasp_ids, store, pool)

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


@dataclass(frozen=True)
class Part:
    """One scene's share of a collection (an object of a set, or the only one): the scene, the grasp ids it
    wants and the store its chunks are written to."""

    spec: SceneSpec
    grasp_ids: list[int]
    store: ChunkStore


def run_chunked(
    spec: SceneSpec,
    task: Task,
    grasp_ids: list[int],
    store: ChunkStore,
    pool: Pool,
    fresh_processes: bool = False,
) -> pd.DataFrame:
    """Every id's rows, reusing finished chunks in `store` and writing each new chunk as it finishes."""
    return run_parts([Part(spec, grasp_ids, store)], task, pool, fresh_processes)[0]


def run_parts(parts: list[Part], task: Task, pool: Pool, fresh_processes: bool = False) -> list[pd.DataFrame]:
    """Each part's rows, its finished chunks reused and each new chunk written to its store as it finishes. One
    pool runs every part's chunks: a worker keeps the worlds of the last few scenes it simulated."""
    chunks: list[tuple[int, list[int]]] = []
    for index, part in enumerate(parts):
        forgotten = part.store.forget_failed()
        if forgotten:
            log.info("running again %d grasps an earlier run recorded as failed", forgotten)
        done = part.store.done_ids()
        todo = [i for i in part.grasp_ids if i not in done]
        if len(todo) < len(part.grasp_ids):
            log.info("resuming: %d of %d grasps already done in %s", len(part.grasp_ids) - len(todo),
                     len(part.grasp_ids), part.store.folder)
        chunks += [(index, todo[i : i + CHUNK_SIZE]) for i in range(0, len(todo), CHUNK_SIZE)]
    total = sum(len(part.grasp_ids) for part in parts)
    left = {index: sum(1 for owner, _ in chunks if owner == index) for index in range(len(parts))}
    bar = tqdm(total=total, initial=total - sum(len(chunk) for _, chunk in chunks), unit="grasp", leave=False,
               desc="grasps" if len(parts) == 1 else f"{len(parts) - sum(map(bool, left.values()))}/{len(parts)} "
                                                      "objects, grasps", disable=not pool.progress)
    specs = [part.spec for part in parts]
    with bar:
        results = _in_process(specs, task, chunks) if pool.workers <= 1 and not fresh_processes else \
            _in_pool(specs, task, chunks, pool.workers)
        for index, rows in results:
            parts[index].store.write(rows)
            bar.update(len(rows))
            left[index] -= 1
            if len(parts) > 1:
                bar.set_description(f"{len(parts) - sum(map(bool, left.values()))}/{len(parts)} objects, grasps")
    frames = []
    for part in parts:
        frame = part.store.frame()
        frames.append(frame[frame["grasp_id"].isin(set(part.grasp_ids))].reset_index(drop=True))
    failed = sum(int((frame["outcome"] == GraspOutcome.FAILED.value).sum()) for frame in frames if "outcome" in frame)
    if 2 * failed > sum(map(len, frames)):
        raise WorkerFault(f"{failed} of {sum(map(len, frames))} grasps could not be run: the worker processes running "
                          "them died twice each (the log names them; the kernel's log says whether it ran out of "
                          "memory, then fewer collect.workers help)")
    return frames


def _in_process(specs: list[SceneSpec], task: Task,
                chunks: list[tuple[int, list[int]]]) -> Iterator[tuple[int, list[dict[str, Any]]]]:
    """The chunks in order, in this process: one scene's world at a time (the chunks come part by part)."""
    current: tuple[int, Simulator] | None = None
    try:
        for index, chunk in chunks:
            if current is None or current[0] != index:
                if current is not None:
                    current[1].close()
                current = (index, Simulator(specs[index]))
            yield index, task(current[1], chunk)
    finally:
        if current is not None:
            current[1].close()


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


def _in_pool(specs: list[SceneSpec], task: Task, chunks: list[tuple[int, list[int]]],
             workers: int) -> Iterator[tuple[int, list[dict[str, Any]]]]:
    """Chunks through a process pool, at most `workers` in flight so a dying worker takes few with it.
    A pool that breaks before any worker is ready never ran a chunk: its chunks are not struck, and the
    second such pool in a row is a WorkerFault."""
    pending = list(reversed(chunks))
    strikes: dict[tuple[int, int], int] = {}
    unstarted = 0  # pools in a row that broke before a worker was ready
    while pending:
        ready = SPAWN.Event()
        pool = ProcessPoolExecutor(workers, mp_context=SPAWN, initializer=init_worker, initargs=(specs, ready))
        running: dict[Future, tuple[int, list[int]]] = {}
        try:
            while pending or running:
                while pending and len(running) < workers:
                    index, chunk = pending.pop()
                    running[pool.submit(run_chunk, task, index, chunk)] = (index, chunk)
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in finished:
                    owned = running.pop(future)
                    try:
                        rows = future.result()
                    except BrokenProcessPool:
                        running[future] = owned  # struck below, with the others in flight
                        raise
                    yield owned[0], rows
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
            for index, chunk in running.values():
                key = (index, chunk[0])
                strikes[key] = strikes.get(key, 0) + 1
                if strikes[key] >= 2:
                    log.error("grasps %d-%d failed twice (worker died); recorded as failed", chunk[0], chunk[-1])
                    yield index, [_failed_row(specs[index], i) for i in chunk]
                else:
                    log.warning("a worker died; retrying grasps %d-%d once", chunk[0], chunk[-1])
                    pending.append((index, chunk))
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

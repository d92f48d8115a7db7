"""The driver above every executor: a collection's grasp ids cut into chunks of `executor.chunk_size`, each finished
chunk written to its part's store at once (graspexp.execution.chunks), so an interrupted collection loses at most the
chunks in flight and a re-run in the same folder only simulates the ids that are missing (and those recorded
`failed`). A chunk whose worker dies is run once more, by whichever executor runs it (graspexp.execution.executors.
ChunkQueue); lost twice, its grasps are recorded as `failed` rows, as is a grasp its sampler found no candidate
for, each with the reason in its `failure` column and the log, and the run goes on, unless most grasps end that
way: then the collection is a WorkerFault, as it is when the workers never get ready (no grasp is recorded `failed`
for workers that never ran one).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable
from contextlib import closing
from dataclasses import dataclass
from functools import partial
from typing import Any

import pandas as pd
from tqdm import tqdm

from graspexp.core.errors import WorkerFault
from graspexp.dataset import FAILURE_COLUMN, GraspOutcome
from graspexp.execution.chunks import ChunkStore
from graspexp.execution.executors import Chunk, ChunkQueue, Executor, LocalExecutor, stopped
from graspexp.execution.worker import Task, collect_task
from graspexp.sim.simulator import SceneSpec, Simulator, failed_row

log = logging.getLogger("graspexp")

LOST_TWICE = "its worker process died twice"  # a given-up chunk's failure


@dataclass(frozen=True)
class Part:
    """One object's share of a collection (a member of a library, or its only object): the scene, the grasp ids it
    wants, the store its chunks are written to, and (`simulator`) how this process makes its simulator of the
    components it built already, if the executor runs the trials here (worker processes build their own)."""

    spec: SceneSpec
    grasp_ids: list[int]
    store: ChunkStore
    simulator: Callable[[], Simulator] | None = None


class Stopped(Exception):
    """A collection told to stop (a run that ends before it needs these grasps): the chunks finished are kept."""


def run_chunked(spec: SceneSpec, task: Task, grasp_ids: list[int], store: ChunkStore, executor: Executor | None = None,
                progress: bool = False, fresh_processes: bool = False,
                stop: threading.Event | None = None) -> pd.DataFrame:
    """Every id's rows, reusing finished chunks in `store` and writing each new chunk as it finishes."""
    return run_parts([Part(spec, grasp_ids, store)], task, executor, progress, fresh_processes, stop)[0]


class _Bar(tqdm):
    """A progress bar locked by a thread lock only. tqdm's default lock also holds a multiprocessing lock, a named
    semaphore, which a sweep's joblib worker, ended by its launcher at Ctrl-C, leaves behind: Python then warns of
    leaked semaphores. A bar is written by one process here, so it needs no lock across processes."""

    _lock = threading.RLock()


def _chunks(parts: list[Part], size: int) -> list[Chunk]:
    """The chunks still to run, part by part, once the failed grasps of earlier runs are forgotten; one log line for
    what a resume takes over."""
    chunks: list[Chunk] = []
    forgotten = done_count = 0
    for index, part in enumerate(parts):
        forgotten += part.store.forget_failed()
        done = part.store.done_ids()
        todo = [i for i in part.grasp_ids if i not in done]
        done_count += len(part.grasp_ids) - len(todo)
        chunks += [(index, todo[i : i + size]) for i in range(0, len(todo), size)]
    if forgotten:
        log.info("running again %d grasps an earlier run recorded as failed", forgotten)
    if done_count:
        total = sum(len(part.grasp_ids) for part in parts)
        where = parts[0].store.folder if len(parts) == 1 else f"{len(parts)} objects' chunk folders"
        log.info("resuming: %d of %d grasps already done in %s", done_count, total, where)
    return chunks


def run_parts(parts: list[Part], task: Task, executor: Executor | None = None, progress: bool = False,
              fresh_processes: bool = False, stop: threading.Event | None = None,
              unit: tuple[str, str] = ("grasp", "object")) -> list[pd.DataFrame]:
    """Each part's rows, its finished chunks reused and each new chunk written to its store as it arrives, whichever
    `executor` runs them (this process when None). `fresh_processes`: never in this process (the label audit).
    `stop`, once set, ends the collection soon, with Stopped (a collection in a background thread, which no Ctrl-C
    reaches; the executor abandons what it can). `unit`: what an id and a part are, for the progress bar and the
    log (a declutter round, of a planner)."""
    executor = executor or LocalExecutor()
    item, whole = unit
    chunks = _chunks(parts, executor.chunk_size)
    total = sum(len(part.grasp_ids) for part in parts)
    left = Counter(index for index, _ in chunks)

    def described() -> str:
        return f"{item}s" if len(parts) == 1 else f"{len(parts) - len(+left)}/{len(parts)} {whole}s, {item}s"

    bar = _Bar(total=total, initial=total - sum(len(chunk) for _, chunk in chunks), unit=item, leave=False,
               desc=described(), disable=not progress)
    specs = [part.spec for part in parts]
    started, before = time.perf_counter(), executor.tally.grasps
    runner = executor.fresh() if fresh_processes else executor
    try:
        local = [part.simulator or part.spec.simulator for part in parts]
        with bar, closing(runner.run(specs, task, ChunkQueue(chunks), stop, local)) as results:
            for finished in results:
                spec = specs[finished.index]
                rows = finished.rows if finished.rows is not None else \
                    [failed_row(spec.gripper["name"], spec.object["name"], i, LOST_TWICE) for i in finished.ids]
                _log_failures(spec, rows)
                parts[finished.index].store.write(rows)
                executor.tally.add(finished)
                bar.update(len(finished.ids))
                left[finished.index] -= 1
                bar.set_description(described())
    finally:
        executor.tally.seconds += time.perf_counter() - started
    if stopped(stop):
        raise Stopped
    if chunks:
        took = time.perf_counter() - started
        log.info("%d %ss in %.1f s (%.1f %ss/s), executor %s, %d workers", executor.tally.grasps - before, item,
                 took, (executor.tally.grasps - before) / took, item, executor.name, runner.workers)
    frames = []
    for part in parts:
        frame = part.store.frame()
        frames.append(frame[frame["grasp_id"].isin(set(part.grasp_ids))].reset_index(drop=True))
    _check_most_ran(frames)
    return frames


def _log_failures(spec: SceneSpec, rows: list[dict[str, Any]]) -> None:
    """One warning per reason for the grasps of a chunk that were not run, naming the object and the grasps."""
    reasons: dict[str, list[int]] = {}
    for row in rows:
        if row.get("outcome") == GraspOutcome.FAILED.value:
            reasons.setdefault(str(row.get(FAILURE_COLUMN)), []).append(int(row["grasp_id"]))
    for reason, ids in reasons.items():
        log.warning("object %s, grasps %s: not run, recorded as failed (%s)", spec.object.get("name"),
                    ", ".join(map(str, ids)), reason)


def _check_most_ran(frames: list[pd.DataFrame]) -> None:
    """A WorkerFault, saying why, when most grasps could not be run."""
    rows = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if "outcome" not in rows or 2 * int((rows["outcome"] == GraspOutcome.FAILED.value).sum()) <= len(rows):
        return
    failed = rows[rows["outcome"] == GraspOutcome.FAILED.value]
    reasons = failed[FAILURE_COLUMN].fillna(LOST_TWICE).value_counts() if FAILURE_COLUMN in failed else \
        pd.Series({LOST_TWICE: len(failed)})
    why = "; ".join(f"{count}: {reason}" for reason, count in reasons.items())
    hint = " (the kernel's log says whether a worker ran out of memory, then fewer executor.workers or " \
           "executor.worlds help)" if LOST_TWICE in reasons.index else ""
    raise WorkerFault(f"{len(failed)} of {len(rows)} grasps could not be run ({why}){hint}")


def simulate_grasps(spec: SceneSpec, grasp_ids: list[int], stream: int, store: ChunkStore,
                    executor: Executor | None = None, progress: bool = False,
                    stop: threading.Event | None = None) -> pd.DataFrame:
    """Dataset rows for `grasp_ids` from `stream`, identical for any executor and number of workers."""
    return run_chunked(spec, partial(collect_task, stream=stream), grasp_ids, store, executor, progress, stop=stop)

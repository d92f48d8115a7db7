"""The collect stage: simulate grasp ids in one or more worker processes and gather the rows."""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from graspexp.simulator import SceneSpec, Simulator

_worker: Simulator | None = None


def _init_worker(spec: SceneSpec) -> None:
    """One simulator per worker process, built once and reused for every chunk it is given.

    Each worker is one simulation thread; numpy/BLAS thread pools would only oversubscribe the cores.
    """
    global _worker
    threadpool_limits(1)
    _worker = Simulator(spec)


def _run_chunk(args: tuple[list[int], int]) -> list[dict[str, Any]]:
    ids, stream = args
    return list(_worker.run(ids, stream))


def _chunks(ids: list[int], size: int) -> list[list[int]]:
    return [ids[i : i + size] for i in range(0, len(ids), size)]


def simulate_grasps(
    spec: SceneSpec, grasp_ids: list[int], stream: int, workers: int = 1, progress: bool = True
) -> pd.DataFrame:
    """Rows for `grasp_ids`, sorted by id, identical for any number of `workers`."""
    bar = tqdm(total=len(grasp_ids), desc="grasps", unit="grasp", disable=not progress, leave=False)
    rows: list[dict[str, Any]] = []
    with bar:
        for chunk in _row_chunks(spec, grasp_ids, stream, workers):
            rows.extend(chunk)
            bar.update(len(chunk))
    return pd.DataFrame(rows).sort_values("grasp_id", ignore_index=True)


def _row_chunks(spec: SceneSpec, grasp_ids: list[int], stream: int, workers: int) -> Iterator[list[dict[str, Any]]]:
    if workers <= 1:
        with Simulator(spec) as simulator:
            for chunk in _chunks(grasp_ids, 10):
                yield list(simulator.run(chunk, stream))
        return
    size = max(1, min(25, len(grasp_ids) // (4 * workers) or 1))
    with mp.get_context("spawn").Pool(workers, initializer=_init_worker, initargs=(spec,)) as pool:
        yield from pool.imap_unordered(_run_chunk, [(chunk, stream) for chunk in _chunks(grasp_ids, size)])


def write_dataset(df: pd.DataFrame, run_dir: Path, stem: str = "dataset") -> Path:
    """Write `<stem>.parquet` (the one training reads) and `<stem>.csv` (for people) into run_dir."""
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / f"{stem}.parquet"
    df.to_parquet(path, index=False)
    df.to_csv(run_dir / f"{stem}.csv", index=False)
    return path

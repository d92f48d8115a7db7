"""The executor seam: the dataset is the same whichever executor runs it, with any worker count and chunk size; a
resume reads the chunk index, not every chunk file; executor=ray without Ray is one line naming the extra."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

from conftest import compose_config, spec_of
from graspexp import scene
from graspexp.core.errors import ConfigError
from graspexp.execution import chunks
from graspexp.execution.chunks import INDEX, ChunkStore
from graspexp.execution.driver import simulate_grasps
from graspexp.execution.executors import LocalExecutor, ProcessExecutor
from graspexp.sim.simulator import COLLECT_STREAM

SMALL = ["debug=small", "sampler=hemisphere_wide", "gripper=two", "object=cube"]


@pytest.mark.slow
def test_every_executor_worker_count_and_chunk_size_gives_the_same_rows(tmp_path: Path) -> None:
    spec, ids = spec_of(compose_config(SMALL)), list(range(14))
    ways = {"local, chunks of 10": LocalExecutor(), "local, chunks of 3": LocalExecutor(chunk_size=3),
            "2 processes, chunks of 4": ProcessExecutor(workers=2, chunk_size=4)}
    frames = {name: simulate_grasps(spec, ids, COLLECT_STREAM, ChunkStore(tmp_path / str(number), "f"), executor)
              for number, (name, executor) in enumerate(ways.items())}
    first = frames.pop("local, chunks of 10")
    for name, frame in frames.items():
        pd.testing.assert_frame_equal(frame, first, check_exact=True, obj=name)
    assert len(list((tmp_path / "1").glob("chunk_*.parquet"))) == 5  # 14 grasps in chunks of 3


def test_a_resume_reads_the_index_not_the_chunk_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    spec, folder = spec_of(compose_config(SMALL)), tmp_path / "chunks"
    simulate_grasps(spec, list(range(6)), COLLECT_STREAM, ChunkStore(folder, "f"), LocalExecutor(chunk_size=2))
    reads: list[Path] = []
    real = pd.read_parquet
    monkeypatch.setattr(chunks.pd, "read_parquet", lambda path, **kw: reads.append(Path(path)) or real(path, **kw))
    assert ChunkStore(folder, "f").done_ids() == set(range(6)) and reads == []
    lines = (folder / INDEX).read_text().splitlines()
    (folder / INDEX).write_text("\n".join(lines[:-1]) + "\n" + lines[-1][:10])  # a run died writing its last line
    store = ChunkStore(folder, "f")
    assert store.done_ids() == set(range(6)) and [path.name for path in reads] == ["chunk_0000004.parquet"]
    assert len((folder / INDEX).read_text().splitlines()) == 3  # rewritten whole


def test_ray_not_installed_is_one_line_naming_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as it does where Ray is not installed
    with pytest.raises(ConfigError) as raised:
        scene(["executor=ray"]).executor  # noqa: B018 - built as the job's checks build it
    message = str(raised.value)
    assert "\n" not in message and 'pip install -e ".[ray]"' in message and message.startswith("executor="), message


def test_local_runs_one_worker_and_says_what_runs_more() -> None:
    with pytest.raises(ConfigError, match=r"executor.workers=2 .*executor=processes or executor=ray"):
        scene(["executor=local", "executor.workers=2"]).executor  # noqa: B018 - built as the checks build it


@pytest.mark.slow
def test_a_grasp_its_sampler_finds_no_candidate_for_is_a_failed_row_saying_why_on_every_executor(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    # One antipodal pair per draw in a narrow cone: on this object the sampler gives up on grasps 0 and 2 and finds
    # pairs for 1 and 3. Those two grasps are not run, whichever executor runs them; the others are, and the job
    # is no config error and no dead worker.
    spec = spec_of(compose_config([*SMALL[:-1], "object=random", "object.index=350", "sampler=antipodal",
                                   "sampler.tries=1", "sampler.friction_coefficient=0.2", "seed=7771"]))
    ids = [0, 1, 2, 3]
    here = simulate_grasps(spec, ids, COLLECT_STREAM, ChunkStore(tmp_path / "here", "f"), LocalExecutor(chunk_size=2))
    pooled = simulate_grasps(spec, ids, COLLECT_STREAM, ChunkStore(tmp_path / "pool", "f"),
                             ProcessExecutor(workers=2, chunk_size=2))
    pd.testing.assert_frame_equal(pooled, here, check_exact=True)
    failed = here[here["outcome"] == "failed"]
    assert failed["grasp_id"].tolist() == [0, 2]
    assert all(reason.startswith("no candidate: sampler.friction_coefficient=0.2") for reason in failed["failure"])
    assert set(here.loc[here["outcome"] != "failed", "grasp_id"]) == {1, 3}
    assert "grasps 0: not run, recorded as failed (no candidate" in caplog.text
    assert "worker died" not in caplog.text

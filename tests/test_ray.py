"""executor=ray on a real Ray cluster of two nodes on this machine (Ray's own cluster utilities, one CPU each), joined
by its address or through Ray Client (ray://): its dataset is the process pool's, bit for bit, a Ray worker killed
mid-collection or Ctrl-C changes nothing that finished, and an address nothing answers at is one line naming the
key. Loopback only: Ray advertises the machine's interface address, so
these run only inside a network namespace with nothing but `lo` (python tests/netns.py python -m pytest ...,
which .ci/run does); outside one they skip.
"""

from __future__ import annotations

import fcntl
import logging
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from conftest import ROOT, answers_ctrl_c, compose_config
from graspexp.core.errors import ConfigError
from graspexp.stages import run
from netns import loopback_only

ray = pytest.importorskip("ray", reason='the Ray tests need the extra: pip install -e ".[ray]"')
from ray.cluster_utils import Cluster  # only once Ray is known to be there

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not loopback_only(), reason="Ray runs only on loopback here: "
                                "python tests/netns.py python -m pytest tests/test_ray.py")]

SET = ["debug=small", "sampler=hemisphere_wide", "gripper=two", "stage=collect", "tracking.enabled=false", "object=random_set",
       "object.split=test", "object.limit=3", "collect.num_grasps=8", "executor.chunk_size=4"]
ONE = ["debug=small", "sampler=hemisphere_wide", "gripper=two", "object=cube", "stage=collect", "tracking.enabled=false",
       "collect.num_grasps=40", "executor.chunk_size=4"]


def unused_port() -> int:
    """A loopback port nothing listens on (now)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


CLIENT_PORT = unused_port()  # the cluster's Ray Client server: executor.address=ray://127.0.0.1:<port>


@pytest.fixture(scope="module")
def one_cluster_at_a_time() -> Iterator[None]:
    """Held while this test process has a cluster up: the suite's other processes (pytest-xdist hands this module's
    tests to any of them) wait for it, since two clusters on one machine share Ray's session files and its Ray
    Client servers' ports (measured: a fresh clone's CI failed two of these tests when both processes had one)."""
    with open(Path(tempfile.gettempdir()) / "graspexp-ray-tests.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


@pytest.fixture(scope="module")
def cluster(one_cluster_at_a_time: None) -> Iterator[Cluster]:
    """A head and one more node, one CPU each; the collections below join it by its address."""
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    nodes = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False,
                                                          "ray_client_server_port": CLIENT_PORT})
    nodes.add_node(num_cpus=1)
    nodes.wait_for_nodes()
    yield nodes
    ray.shutdown()
    nodes.shutdown()


def on(cluster: Cluster) -> list[str]:
    """Every CPU of the cluster (debug=small asks for one worker)."""
    return ["executor=ray", f"executor.address={cluster.address}", "executor.workers=auto"]


def collected(run_dir: Path) -> pd.DataFrame:
    return pd.read_parquet(run_dir / "dataset.parquet")


def test_a_two_node_cluster_collects_the_process_pools_dataset(cluster: Cluster, tmp_path: Path) -> None:
    # Each actor recycled after two chunks: fresh actors take over the objects midway.
    found = run(compose_config([*SET, *on(cluster), "executor.recycle_after=2"]), tmp_path / "ray")
    run(compose_config([*SET, "executor.workers=2"]), tmp_path / "pool")
    pd.testing.assert_frame_equal(collected(tmp_path / "ray"), collected(tmp_path / "pool"), check_exact=True)
    assert found["collect/executor_workers"] == 2 and found["collect/executor_nodes"] == 2
    assert found["collect/grasps_per_s"] > 0 and found["collect/worker_peak_mb"] > 0


def test_ray_client_joins_by_a_ray_address(cluster: Cluster, tmp_path: Path) -> None:
    small = [*ONE, "collect.num_grasps=12"]
    found = run(compose_config([*small, "executor=ray", f"executor.address=ray://127.0.0.1:{CLIENT_PORT}",
                                "executor.workers=auto"]), tmp_path / "client")
    run(compose_config([*small, "executor.workers=1"]), tmp_path / "alone")
    pd.testing.assert_frame_equal(collected(tmp_path / "client"), collected(tmp_path / "alone"), check_exact=True)
    assert found["collect/executor_nodes"] == 2


def _actors() -> list[int]:
    """The processes of the collection's Ray actors (Ray titles them after the actor class)."""
    found = []
    for entry in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if entry.read_bytes().startswith(b"ray::WorldsActor"):
                found.append(int(entry.parent.name))
        except OSError:
            continue
    return found


def test_a_ray_worker_killed_mid_collection_changes_nothing(cluster: Cluster, tmp_path: Path, caplog) -> None:
    chunks = tmp_path / "ray" / "chunks" / "collect"
    killed: list[int] = []

    def kill_one_after_the_first_chunk() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            if list(chunks.glob("chunk_*.parquet")) and _actors():
                killed.append(_actors()[0])
                os.kill(killed[0], signal.SIGKILL)
            time.sleep(0.02)

    killer = threading.Thread(target=kill_one_after_the_first_chunk, daemon=True)
    killer.start()
    with caplog.at_level(logging.WARNING, logger="graspexp"):
        run(compose_config([*ONE, *on(cluster)]), tmp_path / "ray")
    killer.join()
    assert killed and "a Ray worker died" in caplog.text
    run(compose_config([*ONE, "executor.workers=1"]), tmp_path / "alone")
    pd.testing.assert_frame_equal(collected(tmp_path / "ray"), collected(tmp_path / "alone"), check_exact=True)


def test_ctrl_c_keeps_the_finished_chunks_and_leaves_no_actor(cluster: Cluster, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    job = subprocess.Popen([sys.executable, "run.py", *ONE, "collect.num_grasps=400", *on(cluster),
                            f"hydra.run.dir={run_dir}"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, start_new_session=True, preexec_fn=answers_ctrl_c)
    deadline = time.monotonic() + 120
    while not list((run_dir / "chunks" / "collect").glob("chunk_*.parquet")):
        assert time.monotonic() < deadline and job.poll() is None, "no chunk was written"
        time.sleep(0.05)
    os.killpg(job.pid, signal.SIGINT)  # a terminal's Ctrl-C reaches the job's whole process group
    _, err = job.communicate(timeout=60)
    assert job.returncode == 130 and "collect.resume=true" in err and "Traceback" not in err
    assert list((run_dir / "chunks" / "collect").glob("chunk_*.parquet"))
    deadline = time.monotonic() + 30
    while _actors():  # the driver killed them; Ray ends their processes
        assert time.monotonic() < deadline, "actors outlived the job"
        time.sleep(0.1)


def test_an_address_nothing_answers_at_is_one_line_naming_the_key_and_loses_nothing(tmp_path: Path) -> None:
    address = f"127.0.0.1:{unused_port()}"
    small = [*ONE, "collect.num_grasps=8"]
    run(compose_config([*small, "executor.workers=1"]), tmp_path / "run")
    files = sorted((tmp_path / "run" / "chunks" / "collect").iterdir())
    for given in (address, f"ray://{address}"):
        started = time.monotonic()
        with pytest.raises(ConfigError) as raised:
            run(compose_config([*small, "collect.num_grasps=16", "executor=ray", f"executor.address={given}"]),
                tmp_path / "run")
        assert time.monotonic() - started < 30
        message = str(raised.value)
        assert "\n" not in message and message.startswith(f"executor.address='{given}'"), message
        assert "nothing answers" in message
    assert sorted((tmp_path / "run" / "chunks" / "collect").iterdir()) == files

"""Executor benchmark (issue 28): one object-set collection in this process, with the process pool, with Ray on this
machine and on a two-node Ray cluster on this machine, against the physics-only rate of the same trials; and the
per-task overhead from which the chunk size that keeps scheduling under 5 % is projected for N machines. Feeds
docs/benchmarks.md, "Executors".

    python -m benchmarks.executor --repeat 2               # 20 objects x 50 grasps of object=random_set
    python -m benchmarks.executor --objects 4 --grasps 20  # a quick look

Ray runs on loopback only: outside a network namespace with nothing but `lo` the script re-executes itself in one
(tests/netns.py, what the Ray tests use). Everything it writes goes to a temporary directory; the three datasets are
checked bit-identical. The timed runs are interleaved `--repeat` times (pool, Ray here, Ray on two nodes) and the
fastest of each kept: a burst of other people's load only ever slows a run down.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from benchmarks.lab import ROOT, Load, SampledCpu, Timed, own_cpu_seconds, print_machine
from benchmarks.physics import instrumented_run, replay

NETNS = ROOT / "tests" / "netns.py"
TARGET_WALL = 1.10  # Ray's wall time over the pool's, at most
TARGET_RATE = 90.0  # % of the physics-only rate per core, at least
TARGET_OVERHEAD = 5.0  # % scheduling overhead per chunk, at most
RAY_PROCESSES = (b"ray::", b"/ray/")  # actors and idle workers by their titles; raylet, GCS, agents by their paths


def _netns() -> Any:
    spec = importlib.util.spec_from_file_location("netns", NETNS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@dataclass(frozen=True)
class Collected:
    name: str
    workers: int
    nodes: int
    grasps: int
    wall: float
    cpu: float  # the driver's, its workers' and (for Ray) every Ray process's
    peak_mb: float
    frames: list[Any]

    @property
    def rate_per_core(self) -> float:
        """Grasps per CPU second: what a core yields whoever else uses the machine."""
        return self.grasps / self.cpu


def members(objects: int, overrides: list[str]) -> list[Any]:
    from graspexp import scene

    return list(scene(["object=random_set", f"object.limit={objects}", *overrides]).members)


def collect(name: str, executor: Any, scenes: list[Any], grasps: int, folder: Path) -> Collected:
    """The collection as the collect stage runs it (run_parts over each member's store), timed from the driver."""
    from graspexp.execution.chunks import ChunkStore, fingerprint
    from graspexp.execution.driver import Part, run_parts
    from graspexp.execution.worker import collect_task
    from graspexp.sim.simulator import COLLECT_STREAM

    parts = [Part(member.spec, list(range(grasps)), ChunkStore(folder / member.settings.object["name"],
                                                              fingerprint(member.spec, "bench")))
             for member in scenes]
    start, cpu = time.perf_counter(), own_cpu_seconds()
    with SampledCpu(RAY_PROCESSES) as ray_cpu:
        frames = run_parts(parts, partial(collect_task, stream=COLLECT_STREAM), executor)
    wall = time.perf_counter() - start
    return Collected(name, executor.workers, len(executor.tally.nodes), grasps * len(scenes), wall,
                     own_cpu_seconds() - cpu + ray_cpu.seconds, executor.tally.peak_kb / 1024, frames)


def physics_only(scenes: list[Any], grasps: int) -> Timed:
    """CPU and wall seconds of the same trials' physics alone (benchmarks.physics: the replay of their calls)."""
    total = Timed(0.0, 0.0)
    for member in scenes:
        run = instrumented_run(member.spec, list(range(grasps)))
        total = total + replay(member.spec, run.trials).physics
    return total


def round_trip(ray: Any, rows: list[dict[str, Any]], calls: int = 200) -> float:
    """Seconds per call of an actor method returning one chunk's rows, called one after another: what Ray adds to
    a chunk (submission, the result's serialisation and transfer), without the trials."""

    class Echo:
        def rows(self, given: list[dict[str, Any]]) -> list[dict[str, Any]]:
            return given

    actor = ray.remote(num_cpus=1)(Echo).remote()
    ray.get(actor.rows.remote(rows))
    start = time.perf_counter()
    for _ in range(calls):
        ray.get(actor.rows.remote(rows))
    took = (time.perf_counter() - start) / calls
    ray.kill(actor)
    return took


def driver_write(rows: list[dict[str, Any]], folder: Path, chunks: int = 200) -> float:
    """Seconds the driver spends writing one chunk (its parquet file and index line)."""
    from graspexp.execution.chunks import ChunkStore

    store = ChunkStore(folder, "bench")
    start = time.perf_counter()
    for number in range(chunks):
        store.write([{**row, "grasp_id": number * len(rows) + i} for i, row in enumerate(rows)])
    return (time.perf_counter() - start) / chunks


def print_projection(grasp_s: float, task_s: float, write_s: float, cores: int) -> None:
    print(f"\nprojection: a grasp costs {grasp_s * 1000:.0f} ms of one core; Ray adds {task_s * 1000:.2f} ms per "
          f"chunk (round trip), the driver {write_s * 1000:.2f} ms per chunk it writes")
    print(f"{'chunk size':>10} {'overhead per chunk':>19}" + "".join(
        f" {f'driver busy, {n} x {cores} cores':>28}" for n in (1, 10, 100)))
    for size in (1, 2, 5, 10, 25, 50, 100):
        chunk = size * grasp_s
        busy = [n * cores * write_s / chunk for n in (1, 10, 100)]
        print(f"{size:>10} {100 * task_s / (chunk + task_s):>18.2f}%" + "".join(f" {100 * b:>27.0f}%" for b in busy))
    smallest = next(size for size in range(1, 10_000) if task_s / (size * grasp_s + task_s) < TARGET_OVERHEAD / 100)
    print(f"scheduling stays under {TARGET_OVERHEAD:.0f} % from chunks of {smallest} grasps on any number of "
          "machines (each actor keeps the next chunk queued); the one driver keeps up with N machines of "
          f"{cores} cores while its share stays under 100 %: chunks of at least "
          f"{', '.join(f'{max(1, round(n * cores * write_s / grasp_s))} for N={n}' for n in (1, 10, 100))}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--objects", type=int, default=20, help="members of object=random_set (20)")
    parser.add_argument("--grasps", type=int, default=50, help="grasps per object (50)")
    parser.add_argument("--gripper", default="two", help="the gripper option (two)")
    parser.add_argument("--cores", type=int, default=32, help="cores per machine in the projection (32)")
    parser.add_argument("--repeat", type=int, default=1, help="interleave the timed runs this often, keep the fastest")
    args = parser.parse_args()
    netns = _netns()
    if not netns.loopback_only():
        netns.main([sys.executable, "-m", "benchmarks.executor", *sys.argv[1:]])  # does not return

    import ray
    from ray.cluster_utils import Cluster

    from graspexp.execution.executors import LocalExecutor, ProcessExecutor
    from graspexp.execution.ray_cluster import RayExecutor, connect

    load = Load()
    print_machine()
    workers = len(os.sched_getaffinity(0))
    scenes = members(args.objects, [f"gripper={args.gripper}"])
    print(f"object=random_set object.limit={args.objects} gripper={args.gripper}: {len(scenes)} objects x "
          f"{args.grasps} grasps, {workers} workers, chunks of 10")
    timed: dict[str, list[Collected]] = {"processes": [], "ray, this machine": [], "ray, two nodes": []}
    with tempfile.TemporaryDirectory(prefix="graspexp-bench-") as tmp:
        work = Path(tmp)
        alone = collect("local (1 process)", LocalExecutor(), scenes, args.grasps, work / "local")
        started = time.perf_counter()
        connect(None)  # before the cluster exists: with no address, Ray would join the latest one started here
        ray_start = time.perf_counter() - started
        for number in range(args.repeat):
            timed["processes"].append(collect("processes", ProcessExecutor(workers=workers), scenes, args.grasps,
                                              work / f"pool{number}"))
            timed["ray, this machine"].append(collect("ray, this machine", RayExecutor(workers=workers), scenes,
                                                      args.grasps, work / f"ray{number}"))
            print(f"  repeat {number + 1}: pool {timed['processes'][-1].wall:.1f} s, Ray here "
                  f"{timed['ray, this machine'][-1].wall:.1f} s", flush=True)
        rows = timed["processes"][0].frames[0].head(10).to_dict("records")
        task_s = round_trip(ray, rows)
        ray.shutdown()
        started = time.perf_counter()
        cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        connect(cluster.address)
        cluster_start = time.perf_counter() - started
        try:
            for number in range(args.repeat):
                timed["ray, two nodes"].append(collect("ray, two nodes", RayExecutor(address=cluster.address,
                                                                                     workers=2),
                                                       scenes, args.grasps, work / f"cluster{number}"))
                print(f"  repeat {number + 1}: Ray on two nodes {timed['ray, two nodes'][-1].wall:.1f} s", flush=True)
        finally:
            ray.shutdown()
            cluster.shutdown()
        physics = physics_only(scenes, args.grasps)
        write_s = driver_write(rows, work / "writes")
    pool, local, two = (min(runs, key=lambda run: run.wall) for runs in timed.values())
    runs = [alone, pool, local, two]
    for run in runs:
        for mine, theirs in zip(run.frames, pool.frames, strict=True):
            assert mine.equals(theirs), f"{run.name}: the dataset differs from the pool's"
    rate = pool.grasps / physics.cpu
    print(f"\nRay started on this machine in {ray_start:.1f} s, the two-node cluster in {cluster_start:.1f} s "
          "(once per job, not in the times below); the four datasets are bit-identical")
    print(f"{'executor':<20}{'workers':>8}{'nodes':>6}{'wall s':>8}{'grasps/s':>9}{'wall / pool':>12}{'CPU s':>7}"
          f"{'per CPU s':>10}{'of physics':>11}{'peak MB/worker':>15}")
    for run in runs:
        print(f"{run.name:<20}{run.workers:>8}{run.nodes:>6}{run.wall:>8.1f}{run.grasps / run.wall:>9.1f}"
              f"{run.wall / pool.wall:>11.2f}x{run.cpu:>7.1f}{run.rate_per_core:>10.2f}"
              f"{100 * run.rate_per_core / rate:>10.0f}%{run.peak_mb:>15.0f}")
    print(f"physics only: {rate:.2f} grasps per CPU s ({physics.cpu:.1f} CPU s for {pool.grasps} grasps); targets: "
          f"Ray's wall at most {TARGET_WALL:.2f}x the pool's, at least {TARGET_RATE:.0f} % of the physics-only rate")
    print_projection(1 / local.rate_per_core, task_s, write_s, args.cores)
    print(f"\nother processes used {100 * load.others_share():.0f} % of the machine's CPU time during the benchmark")


if __name__ == "__main__":
    main()

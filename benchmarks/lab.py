"""What the benchmarks and the studies share: the machine they ran on and how busy others kept it, clocks, peak
memory, the CPU-bound reference, a combination's scene and one job of run.py.

Run every script from the repository root as a module (`python -m benchmarks.collect`, `python -m studies.samplers`):
the root is then on sys.path, so this module imports as `benchmarks.lab`, and spawned processes inherit that path.
They import it too (pool workers, the CPU-loop processes), so its top level imports only the standard library;
graspexp is imported inside the functions that use it.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import platform
import resource
import subprocess
import sys
import threading
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

if TYPE_CHECKING:
    from graspexp.stages.scene import Scene

ROOT = Path(__file__).resolve().parents[1]  # the repository: run.py and conf/
SEED_COMBOS = ["two-cube", "two-duck", "three-cube", "three-duck"]  # the seed study's gripper-object combinations


# -- what the machine is and how busy it is ----------------------------------------------------------
def cpu_model() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def machine_cpu_seconds() -> float:
    """CPU time all processes on the machine have used since boot, from /proc/stat."""
    user, nice, system, _idle, _iowait, irq, softirq, steal = map(int, Path("/proc/stat").read_text().split()[1:9])
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


def own_cpu_seconds() -> float:
    """CPU time of this process and its finished children (every child here is waited for)."""
    usages = map(resource.getrusage, (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    return sum(u.ru_utime + u.ru_stime for u in usages)


class Load:
    """How much of the machine other processes took while the benchmark ran: its figures mean little if
    colleagues' jobs were competing for the same cores."""

    def __init__(self) -> None:
        self.wall, self.machine, self.own = time.perf_counter(), machine_cpu_seconds(), own_cpu_seconds()

    def others_share(self) -> float:
        wall = time.perf_counter() - self.wall
        others = (machine_cpu_seconds() - self.machine) - (own_cpu_seconds() - self.own)
        return max(0.0, others) / (wall * (os.cpu_count() or 1))


def print_machine() -> None:
    cores = len(os.sched_getaffinity(0))
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"machine: {cores} cores ({os.cpu_count()} online), {cpu_model()}, Python {platform.python_version()}, "
          f"pybullet {version('pybullet')}; load average {load} (1/5/15 min) at start")


# -- timing ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Timed:
    """Wall and CPU seconds of one measurement. CPU time barely moves when other jobs load the machine,
    so it is the steadier figure on a busy one; on a quiet machine the two agree for one process."""

    wall: float
    cpu: float

    def __sub__(self, other: Timed) -> Timed:
        return Timed(self.wall - other.wall, self.cpu - other.cpu)

    def __add__(self, other: Timed) -> Timed:
        return Timed(self.wall + other.wall, self.cpu + other.cpu)


def fastest(times: list[Timed]) -> Timed:
    """The least of each clock over repeats: a burst of load only ever slows a sample down."""
    return Timed(min(t.wall for t in times), min(t.cpu for t in times))


# -- memory ------------------------------------------------------------------------------------------
def _children(root: int) -> list[int]:
    """The spawned (multiprocessing) children of `root`, read from /proc."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
                if ppid == root and b"spawn_main" in (entry / "cmdline").read_bytes():
                    found.append(int(entry.name))
            except (OSError, IndexError, ValueError):  # the process ended while being read
                pass
    return found


def _peak_kb(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


class PeakMemory:
    """Peak RSS (VmHWM) of the spawned workers under `root` (and of `root` itself if asked), sampled from
    /proc while they run. getrusage(RUSAGE_CHILDREN) would give one maximum over every child ever waited for."""

    def __init__(self, root: int, include_root: bool = False, interval: float = 0.5) -> None:
        self.root, self.include_root, self.interval = root, include_root, interval
        self.workers: dict[int, int] = {}
        self.root_kb = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)

    def _poll(self) -> None:
        while not self._stop.is_set():
            for pid in _children(self.root):
                self.workers[pid] = max(self.workers.get(pid, 0), _peak_kb(pid))
            if self.include_root:
                self.root_kb = max(self.root_kb, _peak_kb(self.root))
            self._stop.wait(self.interval)

    def __enter__(self) -> Self:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def workers_mb(self) -> list[float]:
        return [kb / 1024 for kb in self.workers.values() if kb]


class SampledCpu:
    """CPU seconds that processes which are not this one's children used while it ran (Ray's actors and daemons),
    found by a marker in their command line and sampled from /proc: one that ends keeps its last sample, so up to
    `interval` of its time is missed."""

    def __init__(self, markers: tuple[bytes, ...], interval: float = 0.2) -> None:
        self.markers, self.interval = markers, interval
        self.start: dict[int, int] = {}
        self.last: dict[int, int] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)

    def _sample(self) -> dict[int, int]:
        found = {}
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit() and int(entry.name) != os.getpid():
                try:
                    if any(marker in (entry / "cmdline").read_bytes() for marker in self.markers):
                        utime, stime = (entry / "stat").read_text().rsplit(")", 1)[1].split()[11:13]
                        found[int(entry.name)] = int(utime) + int(stime)
                except (OSError, IndexError, ValueError):  # the process ended while being read
                    pass
        return found

    def _poll(self) -> None:
        while not self._stop.is_set():
            self.last.update(self._sample())
            self._stop.wait(self.interval)

    def __enter__(self) -> Self:
        self.start = self._sample()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.last.update(self._sample())

    @property
    def seconds(self) -> float:
        ticks = sum(last - self.start.get(pid, 0) for pid, last in self.last.items())
        return ticks / os.sysconf("SC_CLK_TCK")


# -- the CPU-bound reference -------------------------------------------------------------------------
def cpu_loop(iterations: int) -> int:
    """Pure-Python integer work: no memory traffic, no I/O, so two copies scale as far as the cores let them."""
    x = 0
    for i in range(iterations):
        x = (x * 31 + i) % 1_000_003
    return x


def _timed_cpu_loop(iterations: int, barrier: Any, results: Any) -> None:
    barrier.wait()
    start = time.perf_counter()
    cpu_loop(iterations)
    results.put(time.perf_counter() - start)


def cpu_iterations(seconds: float) -> int:
    """Iterations of `cpu_loop` that take about `seconds` on this machine."""
    start = time.perf_counter()
    cpu_loop(1_000_000)
    return max(1, int(1_000_000 * seconds / (time.perf_counter() - start)))


def cpu_loop_times(iterations: int) -> tuple[float, float]:
    """(t1, t2): one process alone, then two at once, each timing its own loop after a barrier; the
    speed-up for equal total work is 2 * t1 / t2."""
    ctx = mp.get_context("spawn")

    def slowest(n: int) -> float:
        barrier, results = ctx.Barrier(n), ctx.Queue()
        processes = [ctx.Process(target=_timed_cpu_loop, args=(iterations, barrier, results)) for _ in range(n)]
        for process in processes:
            process.start()
        times = [results.get() for _ in processes]
        for process in processes:
            process.join()
        return max(times)

    return slowest(1), slowest(2)


# -- the package as a user runs it ---------------------------------------------------------------------
def combination(combo: str, overrides: Sequence[str] = ()) -> Scene:
    """The scene of a `gripper-object` combination, from the shipped config as a job builds it."""
    from graspexp import scene

    gripper, obj = combo.split("-")
    return scene([f"gripper={gripper}", f"object={obj}", *overrides])


def run_job(args: Sequence[str], allowed: Collection[int] = (0,)) -> subprocess.CompletedProcess[str]:
    """One `python run.py ARGS` from the repository root, its output captured. An exit status outside `allowed`
    stops the script with the command and the end of its stderr: a failed job must not pass for a figure."""
    done = subprocess.run([sys.executable, "run.py", *args], cwd=ROOT, capture_output=True, text=True, check=False)
    if done.returncode not in allowed:
        sys.exit(f"python run.py {' '.join(args)} failed (exit {done.returncode}):\n{done.stderr[-3000:]}")
    return done

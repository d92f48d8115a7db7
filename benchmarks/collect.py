"""Collection benchmark (issue 4): what a grasp trial costs next to the physics it needs, and how it scales.
Feeds docs/benchmarks.md, "Collection".

For each gripper-object combination it prints grasps/s with one worker (`simulate_grasps`, the path collect and
evaluate take), the physics-only rate of the same simulation steps (benchmarks.physics), the framework's overhead
over it, the per-trial rebuild cost, grasps/s with two workers next to a CPU-bound loop's speed-up in the same run,
peak memory per worker and what a worker pays to start (a whole study, timed per stage: benchmarks.study).

    python -m benchmarks.collect --grasps 40 --combos two-cube   # a quick look
    python -m benchmarks.collect --repeat 2 --profile 50         # the figures in docs/benchmarks.md

Everything it writes goes to a temporary directory. Spawned processes (pool workers, the CPU-loop processes)
re-import this module: its top level imports only the standard library and benchmarks' own modules, so a worker
loads no more of graspexp than it needs; graspexp is imported inside the functions that use it.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import multiprocessing as mp
import os
import pstats
import subprocess
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from itertools import count
from pathlib import Path
from typing import TYPE_CHECKING, Any

from benchmarks.lab import (
    ROOT,
    SEED_COMBOS,
    Load,
    PeakMemory,
    Timed,
    combination,
    cpu_iterations,
    cpu_loop_times,
    fastest,
    own_cpu_seconds,
    print_machine,
)
from benchmarks.physics import free_hanging_rate, instrumented_run, replay

if TYPE_CHECKING:
    from graspexp.sim.simulator import SceneSpec

TARGET_OVERHEAD = 10.0  # % over the physics-only rate
TARGET_SCALING = 90.0  # % of the CPU-bound loop's speed-up


# -- the framework as the package runs it ------------------------------------------------------------
def framework_run(spec: SceneSpec, ids: list[int], folder: Path, workers: int) -> tuple[Timed, list[str]]:
    """Time (CPU: this process and its workers) and outcomes of `simulate_grasps`, the path collect and
    evaluate take, chunk files included."""
    from graspexp.execution.chunks import ChunkStore, fingerprint
    from graspexp.execution.driver import simulate_grasps
    from graspexp.execution.executors import ProcessExecutor
    from graspexp.sim.simulator import COLLECT_STREAM

    store = ChunkStore(folder, fingerprint(spec, f"collect:{COLLECT_STREAM}"))
    wall, cpu = time.perf_counter(), own_cpu_seconds()
    frame = simulate_grasps(spec, ids, COLLECT_STREAM, store, ProcessExecutor(workers=workers))
    return Timed(time.perf_counter() - wall, own_cpu_seconds() - cpu), list(frame["outcome"])


def profile(spec: SceneSpec, ids: list[int], folder: Path, lines: int = 25) -> str:
    """cProfile of a one-worker `simulate_grasps`, by own time. pybullet calls made through BulletClient
    (a functools.partial around the builtin) are invisible to cProfile: their time is in the caller's tottime."""
    profiler = cProfile.Profile()
    profiler.enable()
    framework_run(spec, ids, folder, 1)
    profiler.disable()
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(lines)
    return out.getvalue()


def _ready_worker(spec: SceneSpec, barrier: Any) -> None:
    from graspexp.sim.simulator import Simulator

    Simulator(spec).close()  # what collect's worker initializer builds: imports, connection, settled object
    barrier.wait(timeout=300)


def pool_startup(spec: SceneSpec, workers: int) -> float:
    """Seconds until `workers` spawned processes have each imported the engine and built a simulator."""
    ctx = mp.get_context("spawn")
    start = time.perf_counter()
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_ready_worker,
                             initargs=(spec, ctx.Barrier(workers))) as pool:
        for future in [pool.submit(os.getpid) for _ in range(workers)]:
            future.result()
        return time.perf_counter() - start


def import_cost(code: str) -> tuple[float, float]:
    """Seconds and peak MB of a fresh interpreter running `code`: what a spawned worker pays before its first trial."""
    probe = (f"import resource, time\nstart = time.perf_counter()\n{code}\n"
             "print(time.perf_counter() - start, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    seconds, mb = out.split()[-2:]
    return float(seconds), float(mb)


def print_worker_imports() -> None:
    """What a spawned worker imports before its first trial, alone and as a worker of run.py (which
    re-imports run.py as __mp_main__ first)."""
    worker = "graspexp.execution.worker"
    engine = import_cost(f"import {worker}")
    under_run_py = import_cost(f"import runpy\nrunpy.run_path('run.py', run_name='__mp_main__')\nimport {worker}")
    print(f"worker imports: the engine ({worker}) {engine[0]:.2f} s, {engine[1]:.0f} MB; a worker "
          f"of run.py also re-imports run.py as __mp_main__: {under_run_py[0]:.2f} s, {under_run_py[1]:.0f} MB")


# -- one combination ---------------------------------------------------------------------------------
@dataclass
class Figures:
    """The fastest of the repeats for each measurement of one combination."""

    combo: str
    grasps: int
    one_worker: Timed
    physics: Timed
    rebuild: Timed
    two_workers: Timed
    cpu_loop: tuple[float, float]
    peak_mb: list[float]

    def overhead(self, clock: str) -> float:
        """% over the physics-only replay, by wall or CPU time."""
        return 100.0 * (getattr(self.one_worker, clock) / getattr(self.physics, clock) - 1.0)

    def overhead_without_rebuild(self, clock: str) -> float:
        framework = getattr(self.one_worker, clock) - getattr(self.rebuild, clock)
        return 100.0 * (framework / getattr(self.physics, clock) - 1.0)

    @property
    def speedup(self) -> float:
        return self.one_worker.wall / self.two_workers.wall

    @property
    def cpu_speedup(self) -> float:
        return 2.0 * self.cpu_loop[0] / self.cpu_loop[1]

    @property
    def scaling(self) -> float:
        return 100.0 * self.speedup / self.cpu_speedup


def row(label: str, value: str, note: str = "") -> None:
    print(f"  {label:<22} {value:>16}   {note}")


def measure(combo: str, grasps: int, repeat: int, iterations: int, work: Path, profile_grasps: int) -> Figures:
    """Every figure for one combination. The timed runs are interleaved (1 worker, replay, 2 workers, CPU
    loop, then again) and the fastest of `repeat` kept, so a burst of load hits one sample, not one figure."""
    spec = combination(combo).spec
    ids = list(range(grasps))
    runs = count()

    def folder() -> Path:  # a fresh chunk folder per run, or simulate_grasps would resume the last one
        return work / f"{combo}-{next(runs)}"

    framework_run(spec, ids[:1], folder(), 1)  # warm-up: first-call costs (file cache, pyarrow's lazy imports)
    run = instrumented_run(spec, ids)
    steps = sum(t.steps for t in run.trials)
    outcomes = [t.outcome for t in run.trials]
    free = free_hanging_rate(spec, run.trials[0].start)
    startup = pool_startup(spec, 2)
    ones, replays, twos, loops, peaks, same = [], [], [], [], [], True
    for _ in range(repeat):
        one, found_one = framework_run(spec, ids, folder(), 1)
        replays.append(replay(spec, run.trials))
        with PeakMemory(os.getpid()) as memory:  # only here: its polling thread would share the 1-worker run's GIL
            two, found_two = framework_run(spec, ids, folder(), 2)
        loops.append(cpu_loop_times(iterations))
        ones, twos, peaks = [*ones, one], [*twos, two], [*peaks, *memory.workers_mb()]
        same = same and found_one == found_two == outcomes
    loop = (min(t for t, _ in loops), min(t for _, t in loops))
    f = Figures(combo, grasps, fastest(ones), fastest([r.physics for r in replays]),
                fastest([r.rebuild for r in replays]), fastest(twos), loop, peaks)
    deviation = max(r.max_deviation for r in replays)
    counts = Counter(outcomes)
    per_outcome = " | ".join(f"{o} {sum(t.steps for t in run.trials if t.outcome == o) / n:.0f}"
                             for o, n in counts.most_common())
    rest = run.wall - run.step_seconds - run.reset_seconds

    print(f"\n== {combo}: {grasps} grasps, {steps} simulation steps ({steps / grasps:.0f} per grasp); "
          f"outcomes: {', '.join(f'{o} {n}' for o, n in counts.most_common())}; fastest of {repeat}")
    row("1 worker", f"{grasps / f.one_worker.wall:.2f} grasps/s",
        f"{f.one_worker.wall:.2f} s wall, {f.one_worker.cpu:.2f} s CPU through simulate_grasps, chunk files included")
    row("physics-only replay", f"{grasps / f.physics.wall:.2f} grasps/s",
        f"= {steps / f.physics.wall:.0f} steps/s; {f.physics.wall:.2f} s wall, {f.physics.cpu:.2f} s CPU for the same "
        f"steps and control calls, rebuild apart; "
        f"{'reproduces every trial exactly' if deviation == 0.0 else f'final poses differ by up to {deviation:.2e} m'}")
    row("framework overhead", f"{f.overhead('cpu'):.1f} % CPU",
        f"{f.overhead('wall'):.1f} % wall (target <= {TARGET_OVERHEAD:.0f} %); without the per-trial rebuild "
        f"{f.overhead_without_rebuild('cpu'):.1f} % CPU, {f.overhead_without_rebuild('wall'):.1f} % wall")
    row("per-trial rebuild", f"{1000 * f.rebuild.wall / grasps:.2f} ms/trial",
        f"{1000 * f.rebuild.cpu / grasps:.2f} ms CPU; world.reset: bodies parked, contact caches emptied, "
        f"state restored, bodies placed = {100 * f.rebuild.cpu / f.one_worker.cpu:.1f} % of the 1-worker CPU time")
    row("in-run wall time", f"{100 * run.step_seconds / run.wall:.1f} % steps",
        f"inside stepSimulation during Simulator.run ({run.wall:.2f} s); "
        f"rebuild {100 * run.reset_seconds / run.wall:.1f} %, the rest {100 * rest / run.wall:.1f} % "
        f"= {1e6 * rest / steps:.1f} us per step")
    row("steps per grasp", "by outcome", per_outcome)
    row("free-hanging hand", f"{free:.0f} steps/s", "no grasp contacts: why a contact-free baseline would mislead")
    row("2 workers", f"{grasps / f.two_workers.wall:.2f} grasps/s",
        f"{f.two_workers.wall:.2f} s, speed-up {f.speedup:.2f}x "
        f"({f.one_worker.wall / (f.two_workers.wall - startup):.2f}x without the {startup:.2f} s a 2-worker pool "
        f"takes to start); CPU {f.two_workers.cpu:.2f} s")
    row("CPU-bound loop", f"{f.cpu_speedup:.2f}x", f"speed-up with 2 processes in this run; scaling ratio "
        f"{f.scaling:.0f} % (target >= {TARGET_SCALING:.0f} %)")
    row("peak RSS per worker", f"{max(peaks, default=0):.0f} MB",
        f"largest VmHWM of {len(peaks)} worker processes (smallest {min(peaks, default=0):.0f} MB)")
    row("outcomes identical", "yes" if same else "NO", "in the instrumented, 1-worker and 2-worker runs")
    if profile_grasps:
        print(f"\n-- profile of {profile_grasps} grasps, 1 worker ({combo})")
        print(profile(spec, ids[:profile_grasps], folder()))
    return f


def print_summary(figures: list[Figures]) -> None:
    print("\n== summary (overheads in % over the physics-only replay; CPU time is the steadier on a busy machine)")
    print(f"  {'combo':<11}{'g/s 1w':>8}{'phys g/s':>9}{'ovh CPU':>8}{'ovh wall':>9}{'-rebuild':>9}{'reset ms':>9}"
          f"{'g/s 2w':>8}{'speedup':>8}{'CPU loop':>9}{'scaling':>8}{'MB/worker':>10}")
    for f in figures:
        print(f"  {f.combo:<11}{f.grasps / f.one_worker.wall:>8.2f}{f.grasps / f.physics.wall:>9.2f}"
              f"{f.overhead('cpu'):>8.1f}{f.overhead('wall'):>9.1f}{f.overhead_without_rebuild('cpu'):>9.1f}"
              f"{1000 * f.rebuild.wall / f.grasps:>9.2f}"
              f"{f.grasps / f.two_workers.wall:>8.2f}{f.speedup:>8.2f}{f.cpu_speedup:>9.2f}{f.scaling:>7.0f}%"
              f"{max(f.peak_mb, default=0):>10.0f}")
    print("  (-rebuild: CPU-time overhead without the per-trial world rebuild)")
    for clock in ("cpu", "wall"):
        over = [f.combo for f in figures if f.overhead(clock) > TARGET_OVERHEAD]
        verdict = "met" if not over else "missed by " + ", ".join(over)
        print(f"  overhead <= {TARGET_OVERHEAD:.0f} % ({clock}): {verdict}")
    under = [f.combo for f in figures if f.scaling < TARGET_SCALING]
    print(f"  scaling >= {TARGET_SCALING:.0f} %: {'met' if not under else 'missed by ' + ', '.join(under)}")


# -- entry point -------------------------------------------------------------------------------------
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grasps", type=int, default=100, help="grasps per combination (default 100)")
    parser.add_argument("--combos", default=",".join(SEED_COMBOS),
                        help=f"comma-separated, from {','.join(SEED_COMBOS)}")
    parser.add_argument("--repeat", type=int, default=1, help="run each timed step this often, keep the fastest")
    parser.add_argument("--cpu-seconds", type=float, default=2.0, help="length of one CPU-bound reference loop")
    parser.add_argument("--profile", type=int, default=0, metavar="N", help="also print a cProfile of N grasps")
    parser.add_argument("--no-table", action="store_true", help="skip the per-combination figures")
    args = parser.parse_args()
    combos = args.combos.split(",")
    unknown = sorted(set(combos) - set(SEED_COMBOS))
    if unknown:
        parser.error(f"unknown combos {unknown}; choose from {SEED_COMBOS}")

    load = Load()
    print_machine()
    with tempfile.TemporaryDirectory(prefix="graspexp-bench-") as tmp:
        work = Path(tmp)
        if not args.no_table:
            print_worker_imports()
            iterations = cpu_iterations(args.cpu_seconds)
            figures = [measure(c, args.grasps, args.repeat, iterations, work, args.profile) for c in combos]
            print_summary(figures)
    load_now = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"\nother processes used {100 * load.others_share():.0f} % of the machine's CPU time during the benchmark "
          f"(load average {load_now} at the end)")


if __name__ == "__main__":
    main()

"""Collection benchmark (issue 4): what a grasp trial costs next to the physics it needs, and how it scales.

For each gripper-object combination it prints grasps/s with one worker, the physics-only rate of the same
simulation steps, the framework's overhead over it, the per-trial rebuild cost, grasps/s with two workers
next to a CPU-bound loop's speed-up in the same run, and peak memory per worker. `--full` times the real
`python run.py -m ... stage=all` over the combinations at the report's size. See README, "Benchmarks".

    python benchmarks/collect_benchmark.py --grasps 40 --combos two-cube   # a quick look
    python benchmarks/collect_benchmark.py --repeat 2 --profile 50 --full  # the figures in the README

Everything it writes goes to a temporary directory. Spawned processes (pool workers, the CPU-loop
processes) re-import this file, so its top level imports only the standard library: they load no more of
graspexp than a worker needs. graspexp itself is imported inside the functions that use it.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import multiprocessing as mp
import os
import platform
import pstats
import re
import resource
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from datetime import datetime
from importlib.metadata import version
from itertools import count
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
COMBOS = ["two-cube", "two-duck", "three-cube", "three-duck"]
CONTROL_CALLS = ("changeConstraint", "setJointMotorControl2")  # the only state-changing calls after a reset
TARGET_OVERHEAD = 10.0  # % over the physics-only rate
TARGET_SCALING = 90.0  # % of the CPU-bound loop's speed-up
TARGET_FULL = 60.0  # s for stage=all of the four combinations


# -- machine -----------------------------------------------------------------------------------------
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


# -- memory ------------------------------------------------------------------------------------------
def _children(root: int) -> list[int]:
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

    def __enter__(self) -> PeakMemory:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def workers_mb(self) -> list[float]:
        return [kb / 1024 for kb in self.workers.values() if kb]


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


# -- composing the scene -----------------------------------------------------------------------------
def compose(gripper: str, obj: str) -> Any:
    """The shipped config, composed the way run.py composes it (see tests/conftest.py)."""
    from hydra import compose as hydra_compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=[f"gripper={gripper}", f"object={obj}"])


def scene(combo: str) -> Any:
    from graspexp.pipeline import scene_spec

    return scene_spec(compose(*combo.split("-")))


# -- the framework, as the package runs it -----------------------------------------------------------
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
    return Timed(min(t.wall for t in times), min(t.cpu for t in times))


def framework_run(spec: Any, ids: list[int], folder: Path, workers: int) -> tuple[Timed, list[str]]:
    """Time (CPU: this process and its workers) and outcomes of `simulate_grasps`, the path collect and
    evaluate take, chunk files included."""
    from graspexp.collect import ChunkStore, fingerprint, simulate_grasps
    from graspexp.simulator import COLLECT_STREAM

    store = ChunkStore(folder, fingerprint(spec, f"collect:{COLLECT_STREAM}"))
    wall, cpu = time.perf_counter(), own_cpu_seconds()
    frame = simulate_grasps(spec, ids, COLLECT_STREAM, store, workers, progress=False)
    return Timed(time.perf_counter() - wall, own_cpu_seconds() - cpu), list(frame["outcome"])


def _ready_worker(spec: Any, barrier: Any) -> None:
    from graspexp.simulator import Simulator

    Simulator(spec).close()  # what collect's worker initializer builds: imports, connection, settled object
    barrier.wait(timeout=300)


def pool_startup(spec: Any, workers: int) -> float:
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


# -- the instrumented run and the physics-only replay ------------------------------------------------
@dataclass
class TrialLog:
    """One trial as the physics saw it: its start pose, every state-changing call after the reset, the result."""

    start: Any
    calls: list[tuple[str, tuple, dict]] = field(default_factory=list)
    steps: int = 0
    outcome: str = ""
    final: tuple[float, float, float] = (math.nan,) * 3


class Recorder:
    """Wraps one Simulator from outside, leaving the package unchanged: instance attributes on its client
    and world shadow `stepSimulation`, the control calls and `reset`, to time the physics and the rebuild
    and to log each trial's calls for the replay. Reads no private state."""

    def __init__(self, simulator: Any) -> None:
        world, client = simulator.world, simulator.world.client
        self.trials: list[TrialLog] = []
        self.step_seconds = self.reset_seconds = 0.0
        self._recording = False
        self._step, self._reset = client.stepSimulation, world.reset
        client.stepSimulation = self._timed_step
        for name in CONTROL_CALLS:
            setattr(client, name, self._logged(name, getattr(client, name)))
        world.reset = self._timed_reset

    def _timed_step(self) -> None:
        if not self._recording:  # the steps that empty contact caches inside world.reset belong to the reset
            self._step()
            return
        self.trials[-1].calls.append(("stepSimulation", (), {}))
        self.trials[-1].steps += 1
        start = time.perf_counter()
        self._step()
        self.step_seconds += time.perf_counter() - start

    def _logged(self, name: str, call: Callable[..., Any]) -> Callable[..., Any]:
        def logged(*args: Any, **kwargs: Any) -> Any:
            if self._recording:  # the gripper's own calls while being placed belong to the reset
                self.trials[-1].calls.append((name, args, kwargs))
            return call(*args, **kwargs)

        return logged

    def _timed_reset(self, tcp: Any) -> None:
        self._recording = False
        start = time.perf_counter()
        self._reset(tcp)
        self.reset_seconds += time.perf_counter() - start
        self.trials.append(TrialLog(tcp))
        self._recording = True


@dataclass
class Instrumented:
    trials: list[TrialLog]
    wall: float
    step_seconds: float
    reset_seconds: float


def instrumented_run(spec: Any, ids: list[int]) -> Instrumented:
    """The trials of `ids` through `Simulator.run` (what a worker runs per chunk), timed from outside."""
    from graspexp.simulator import COLLECT_STREAM, Simulator

    with Simulator(spec) as simulator:
        recorder = Recorder(simulator)
        start = time.perf_counter()
        rows = list(simulator.run(ids, COLLECT_STREAM))
        wall = time.perf_counter() - start
    for trial, row in zip(recorder.trials, rows, strict=True):
        trial.outcome, trial.final = row["outcome"], (row["final_x"], row["final_y"], row["final_z"])
    return Instrumented(recorder.trials, wall, recorder.step_seconds, recorder.reset_seconds)


@dataclass
class Replay:
    physics: Timed
    rebuild: Timed  # all the trials' world.reset calls
    max_deviation: float  # m between a replayed trial's final object position and the real trial's


def replay(spec: Any, trials: list[TrialLog]) -> Replay:
    """Physics only: for each trial, `world.reset` (timed apart) and then exactly its steps and control
    calls, bound once to the client, with no framework code between them. Same scene, same contacts."""
    from graspexp.simulator import Simulator

    with Simulator(spec) as simulator:
        world, client = simulator.world, simulator.world.client
        bound = {name: getattr(client, name) for name in ("stepSimulation", *CONTROL_CALLS)}
        scripts = [[(bound[name], args, kwargs) for name, args, kwargs in trial.calls] for trial in trials]
        physics = rebuild = Timed(0.0, 0.0)
        deviation = 0.0
        for trial, script in zip(trials, scripts):
            start = Timed(time.perf_counter(), time.process_time())
            world.reset(trial.start)
            reset_done = Timed(time.perf_counter(), time.process_time())
            for call, args, kwargs in script:
                call(*args, **kwargs)
            end = Timed(time.perf_counter(), time.process_time())
            physics, rebuild = physics + (end - reset_done), rebuild + (reset_done - start)
            deviation = max(deviation, math.dist(world.object.frame(client).position, trial.final))
    return Replay(physics, rebuild, deviation)


def free_hanging_rate(spec: Any, start: Any, steps: int = 1000) -> float:
    """Steps/s of the open hand hanging at a start pose: no grasp contacts, so faster than real trials."""
    from graspexp.simulator import Simulator

    with Simulator(spec) as simulator:
        simulator.world.reset(start)
        step = simulator.world.client.stepSimulation
        begin = time.perf_counter()
        for _ in range(steps):
            step()
        return steps / (time.perf_counter() - begin)


def profile(spec: Any, ids: list[int], folder: Path, lines: int = 25) -> str:
    """cProfile of a one-worker `simulate_grasps`, by own time. pybullet calls made through BulletClient
    (a functools.partial around the builtin) are invisible to cProfile: their time is in the caller's tottime."""
    profiler = cProfile.Profile()
    profiler.enable()
    framework_run(spec, ids, folder, 1)
    profiler.disable()
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(lines)
    return out.getvalue()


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
    spec = scene(combo)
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


# -- the full run ------------------------------------------------------------------------------------
LOG_LINE = re.compile(r"^\[(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3})\]\[[^]]*\]\[\w+\] - (.*)$")


def stage_times(log: Path, started: float, ended: float) -> dict[str, float]:
    """Seconds from `started` (the process start, or the previous job's end) to the job's first stage
    (imports, config), per stage, and from the job's last log line to `ended`, read from its run.log."""
    marks = []
    for line in log.read_text().splitlines():
        match = LOG_LINE.match(line)
        if match:
            marks.append((datetime.strptime(match[1], "%Y-%m-%d %H:%M:%S,%f").timestamp(), match[2]))
    stages = [(t, text.split()[1]) for t, text in marks if text.startswith("stage ")]
    if not stages:
        return {}
    times = {"start-up": stages[0][0] - started}
    for (t, name), (t_next, _) in zip(stages, [*stages[1:], (marks[-1][0], "")]):
        times[name] = t_next - t
    times["finish"] = ended - marks[-1][0]
    return times


def full_run(combos: list[str], grasps: int, workers: str, n_jobs: str, tracking: bool, work: Path) -> None:
    """The four combinations as a user runs them: one `python run.py -m ...` multirun of `stage=all`,
    its jobs one after another in one process (start-up paid once), with the shipped defaults unless told."""
    store = work / "full"
    grippers = ",".join(dict.fromkeys(c.split("-")[0] for c in combos))
    objects = ",".join(dict.fromkeys(c.split("-")[1] for c in combos))
    common = [f"gripper={grippers}", f"object={objects}", "stage=all", f"collect.num_grasps={grasps}",
              f"collect.workers={workers}", f"train.n_jobs={n_jobs}", "collect.progress=false",
              f"paths.outputs={store}/outputs"]
    common += [f"tracking.uri=sqlite:///{store}/mlflow.db", f"tracking.artifact_root={store}/mlartifacts"] \
        if tracking else ["tracking.enabled=false"]
    print(f"\n== full run: python run.py -m {' '.join(common)}")
    args = [sys.executable, "run.py", "-m", *common, f"hydra.sweep.dir={store}/sweep"]
    started, begin = time.time(), time.perf_counter()
    process = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with PeakMemory(process.pid, include_root=True) as memory:
        out, err = process.communicate()
    wall, ended = time.perf_counter() - begin, time.time()
    if process.returncode != 0:
        print(f"  FAILED (exit {process.returncode}) after {wall:.1f} s:\n{err[-3000:]}")
        return
    job_dirs = sorted((store / "sweep").glob("[0-9]*_*"), key=lambda d: int(d.name.split("_")[0]))
    previous_end = started
    for job_dir in job_dirs:
        times = stage_times(job_dir / "run.log", previous_end, ended)
        previous_end = ended - times.pop("finish", 0.0)
        metrics = json.loads((job_dir / "metrics.json").read_text())
        stages = ", ".join(f"{k} {v:.1f}" for k, v in times.items())
        print(f"  {job_dir.name.split('_', 1)[1]:<11}{sum(times.values()):>7.1f} s   {stages} s; "
              f"{metrics['collect/grasps']:.0f} grasps + {metrics['eval/grasps']:.0f} usable fresh ones, success rate "
              f"{metrics['collect/success_rate']:.3f}, eval balanced accuracy {metrics['eval/balanced_accuracy']:.3f}")
    workers_mb = " ".join(f"{mb:.0f}" for mb in memory.workers_mb()) or "none"
    print(f"  {'total':<11}{wall:>7.1f} s   wall of the whole command (target < {TARGET_FULL:.0f} s for the four "
          f"combinations), {ended - previous_end:.1f} s of it after the last job; peak RSS run.py "
          f"{memory.root_kb / 1024:.0f} MB, workers (MB) {workers_mb}")


# -- entry point -------------------------------------------------------------------------------------
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grasps", type=int, default=100, help="grasps per combination (default 100)")
    parser.add_argument("--combos", default=",".join(COMBOS), help=f"comma-separated, from {','.join(COMBOS)}")
    parser.add_argument("--repeat", type=int, default=1, help="run each timed step this often, keep the fastest")
    parser.add_argument("--cpu-seconds", type=float, default=2.0, help="length of one CPU-bound reference loop")
    parser.add_argument("--profile", type=int, default=0, metavar="N", help="also print a cProfile of N grasps")
    parser.add_argument("--no-table", action="store_true", help="skip the per-combination figures")
    parser.add_argument("--full", action="store_true", help="time python run.py -m ... stage=all over the combinations")
    parser.add_argument("--full-grasps", type=int, default=250, help="collect.num_grasps of the full run (250)")
    parser.add_argument("--full-workers", default="auto", help="collect.workers of the full run (auto, the default)")
    parser.add_argument("--full-jobs", default="auto", help="train.n_jobs of the full run (auto, the default)")
    parser.add_argument("--tracking", action="store_true", help="the full run logs to a temporary MLflow SQLite store")
    args = parser.parse_args()
    combos = args.combos.split(",")
    unknown = sorted(set(combos) - set(COMBOS))
    if unknown:
        parser.error(f"unknown combos {unknown}; choose from {COMBOS}")
    grippers, objects = {c.split("-")[0] for c in combos}, {c.split("-")[1] for c in combos}
    if args.full and len(set(combos)) != len(grippers) * len(objects):
        parser.error("--full runs a multirun over grippers x objects: give every pair of the combos' grippers "
                     "and objects")

    load = Load()
    print_machine()
    with tempfile.TemporaryDirectory(prefix="graspexp-bench-") as tmp:
        work = Path(tmp)
        if not args.no_table:
            engine = import_cost("import graspexp.worker")
            under_run_py = import_cost("import runpy\nrunpy.run_path('run.py', run_name='__mp_main__')\n"
                                       "import graspexp.worker")
            print(f"worker imports: the engine (graspexp.worker) {engine[0]:.2f} s, {engine[1]:.0f} MB; a worker "
                  f"of run.py also re-imports run.py as __mp_main__: {under_run_py[0]:.2f} s, {under_run_py[1]:.0f} MB")
            iterations = cpu_iterations(args.cpu_seconds)
            figures = [measure(c, args.grasps, args.repeat, iterations, work, args.profile) for c in combos]
            print_summary(figures)
        if args.full:
            full_run(combos, args.full_grasps, args.full_workers, args.full_jobs, args.tracking, work)
    load_now = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"\nother processes used {100 * load.others_share():.0f} % of the machine's CPU time during the benchmark "
          f"(load average {load_now} at the end)")


if __name__ == "__main__":
    main()

"""A whole study as a user runs it: `python run.py experiment=seed_report` (or the Quickstart's `python run.py`),
timed from outside, with each job's stages as the stages time themselves (their `time/` metrics: wall and CPU
seconds, worker processes included), next to the physics-only time of the same trials. Feeds docs/benchmarks.md,
"A whole study".

    python -m benchmarks.study --repeat 3                  # experiment=seed_report, best of 3
    python -m benchmarks.study --quickstart --repeat 3     # python run.py
    python -m benchmarks.study --physics -- protocol.quiescent_hold=false   # overrides after --

Each run writes into a fresh temporary outputs/ (its MLflow store included), so no run resumes another.
The physics-only time replays each combination's collected and fresh trials' simulation calls alone
(benchmarks.physics): what the same labels cost without the framework, its learning and its tracking.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from benchmarks.lab import Load, Timed, combination, own_cpu_seconds, print_machine, run_job
from benchmarks.physics import instrumented_run, replay

STAGES = ("collect", "train", "evaluate")
TARGETS = {"seed_report": 75.0, "quickstart": 30.0}  # s of wall time on a 2-core machine (issue 27)
CPU_TARGETS = {"seed_report": 140.0}  # CPU s, the same


def run_study(study: str, overrides: list[str], work: Path) -> tuple[Timed, dict[str, dict[str, float]], Timed | None]:
    """One run of the command into `work`: its wall and CPU seconds, each job's metrics by combination, and the
    time of the sweep's report (which the sweep's parent run holds), if it wrote one."""
    wall, cpu = time.perf_counter(), own_cpu_seconds()
    run_job([*(["experiment=seed_report"] if study == "seed_report" else []), f"paths.outputs={work}/outputs",
             "collect.progress=false", *overrides])
    timed = Timed(time.perf_counter() - wall, own_cpu_seconds() - cpu)
    jobs = {}
    for path in sorted((work / "outputs").glob("**/metrics.json")):
        if "mlartifacts" in path.parts:  # the copy logged to MLflow
            continue
        metrics = json.loads(path.read_text())
        if "time/collect_wall_s" in metrics:  # a job, not the sweep's report
            jobs[path.parent.name.rsplit("_", 1)[-1]] = metrics
    return timed, jobs, report_time(work / "outputs" / "mlflow.db")


def report_time(store: Path) -> Timed | None:
    import mlflow

    client = mlflow.MlflowClient(f"sqlite:///{store}")
    for experiment in client.search_experiments():
        for run in client.search_runs([experiment.experiment_id], "metrics.`time/report_wall_s` > 0"):
            return Timed(run.data.metrics["time/report_wall_s"], run.data.metrics["time/report_cpu_s"])
    return None


def physics_only(combo: str, metrics: dict[str, float], overrides: list[str]) -> Timed:
    """The physics of the job's collected and fresh trials, replayed without the framework."""
    from graspexp.sim.simulator import COLLECT_STREAM, EVALUATE_STREAM

    spec = combination(combo, overrides).spec
    total = Timed(0.0, 0.0)
    for stream, count in ((COLLECT_STREAM, metrics["collect/grasps"]), (EVALUATE_STREAM, metrics["eval/grasps"])):
        total = total + replay(spec, instrumented_run(spec, list(range(int(count))), stream).trials).physics
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quickstart", action="store_true", help="time `python run.py` instead of the seed study")
    parser.add_argument("--repeat", type=int, default=1, help="runs of the command; the fastest is reported")
    parser.add_argument("--physics", action="store_true", help="also the physics-only time of each job's trials")
    parser.add_argument("overrides", nargs="*", help="config overrides (after --)")
    args = parser.parse_args()
    study = "quickstart" if args.quickstart else "seed_report"
    load = Load()
    print_machine()
    runs = []
    for number in range(args.repeat):
        with tempfile.TemporaryDirectory(prefix="graspexp-study-") as tmp:
            runs.append(run_study(study, args.overrides, Path(tmp)))
        print(f"run {number + 1}: {runs[-1][0].wall:.1f} s wall, {runs[-1][0].cpu:.1f} s CPU")
    timed, jobs, report = min(runs, key=lambda found: found[0].wall)
    command = "python run.py" + (" experiment=seed_report" if study == "seed_report" else "")
    print(f"\n{command} {' '.join(args.overrides)}: best of {args.repeat}, {timed.wall:.1f} s wall "
          f"(target {TARGETS[study]:.0f} s), {timed.cpu:.1f} s CPU"
          + (f" (target {CPU_TARGETS[study]:.0f} s)" if study in CPU_TARGETS else ""))
    print(f"{'job':<12}" + "".join(f"{stage + ' wall/CPU s':>22}" for stage in STAGES) +
          ("   physics-only wall/CPU s" if args.physics else ""))
    for combo, metrics in jobs.items():
        line = f"{combo:<12}" + "".join(
            f"{metrics[f'time/{stage}_wall_s']:>14.1f} /{metrics[f'time/{stage}_cpu_s']:>6.1f}" for stage in STAGES)
        if args.physics:
            physics = physics_only(combo, metrics, args.overrides)
            line += f"   {physics.wall:>13.1f} /{physics.cpu:>6.1f}"
        print(line)
    staged = sum(metrics[f"time/{stage}_wall_s"] for metrics in jobs.values() for stage in STAGES)
    if report is not None:
        print(f"{'report':<12}{report.wall:>14.1f} /{report.cpu:>6.1f}   (the sweep's, once)")
        staged += report.wall
    if timed.wall >= staged:
        print(f"{'the rest':<12}{timed.wall - staged:>14.1f} s wall: start-up, config checks, tracking, exit")
    else:  # a parallel launcher: the jobs' stages overlapped
        print(f"{'the rest':<12}{'':>14} the jobs ran side by side: their stages add up to {staged:.1f} s of wall time")
    print(f"\nother processes used {100 * load.others_share():.0f} % of the machine's CPU time meanwhile "
          f"(load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end)")


if __name__ == "__main__":
    main()

"""What the pictures cost a run (issue 18): `python run.py` with render.enabled=true against false. Feeds
docs/how-to/pictures.md, "Cost".

Runs alternate (true, false, true, ...) so a burst of load from other jobs hits both kinds alike. Each run
gets its own run directory and MLflow store in a temporary folder; wall and CPU seconds (of run.py and its
collection workers) are printed per run, then the least of each kind and the increase. A busy machine
slows wall time: CPU time is the steadier figure there.

    nice -n 5 python -m benchmarks.render --repeat 3               # the Quickstart run, as in the docs
    python -m benchmarks.render --repeat 1 debug=small             # a quick look
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from benchmarks.lab import Load, Timed, fastest, own_cpu_seconds, print_machine, run_job

TARGET = 10.0  # % the pictures may add to a Quickstart run


def timed_run(folder: Path, render: bool, overrides: list[str]) -> Timed:
    run_dir = folder / f"run_{time.monotonic_ns()}_render_{str(render).lower()}"
    wall, cpu = time.perf_counter(), own_cpu_seconds()
    run_job([f"render.enabled={str(render).lower()}", "collect.progress=false", f"hydra.run.dir={run_dir}",
             f"tracking.uri=sqlite:///{folder}/mlflow.db", f"tracking.artifact_root={folder}/artifacts", *overrides])
    return Timed(time.perf_counter() - wall, own_cpu_seconds() - cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each kind")
    parser.add_argument("--out", type=Path, help="keep the runs here (default: a temporary folder)")
    parser.add_argument("overrides", nargs="*", help="config overrides for every run (none: the Quickstart run)")
    args = parser.parse_args()
    print_machine()
    print(f"python run.py {' '.join(args.overrides)} render.enabled=true|false, {args.repeat} runs each, alternating")
    times: dict[bool, list[Timed]] = {True: [], False: []}
    load = Load()
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.out or Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        for _ in range(args.repeat):  # the first run also creates the MLflow store: counted against the pictures
            for render in (True, False):
                found = timed_run(folder, render, args.overrides)
                times[render].append(found)
                print(f"  render.enabled={str(render).lower():5}  wall {found.wall:7.1f} s  cpu {found.cpu:7.1f} s",
                      flush=True)
    on, off = fastest(times[True]), fastest(times[False])
    print(f"fastest: on wall {on.wall:.1f} s cpu {on.cpu:.1f} s; off wall {off.wall:.1f} s cpu {off.cpu:.1f} s")
    print(f"increase: wall {100 * (on.wall / off.wall - 1):+.1f} %, cpu {100 * (on.cpu / off.cpu - 1):+.1f} % "
          f"(target <= {TARGET:.0f} %); other processes took {100 * load.others_share():.0f} % of the machine")


if __name__ == "__main__":
    main()

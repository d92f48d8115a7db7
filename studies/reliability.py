"""Reliability figures, each from real `python run.py` processes in a temporary directory, printed, not asserted.
Feeds docs/reliability.md, one section per subcommand: "Many jobs at once", "SIGKILL at random points, then
resume" and "A tracking server stopped mid-sweep".

    python -m studies.reliability many-jobs   # a joblib sweep of 16 jobs into one fresh SQLite store
    python -m studies.reliability kills       # SIGKILL at random points of collect, train and evaluate; resume
    python -m studies.reliability server      # the tracking server stopped mid-sweep, then restarted

`--help` on each gives its sizes.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections import Counter
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path

import pandas as pd
from benchmarks.lab import ROOT, print_machine

STAGES = ("collect", "train", "evaluate")
STAGE_LINE = re.compile(r"^\[(?P<time>[\d-]+ [\d:,]+)\]\[graspexp\]\[INFO\] - stage (?P<stage>\w+)$", re.MULTILINE)
LOG_TIME = re.compile(r"^\[(?P<time>[\d-]+ [\d:,]+)\]", re.MULTILINE)
FAIL_FAST = {"MLFLOW_HTTP_REQUEST_MAX_RETRIES": "0", "MLFLOW_HTTP_REQUEST_TIMEOUT": "5"}  # the docs' advice


# -- running run.py ----------------------------------------------------------------------------------
class Job:
    """One `python run.py ...` in its own session (so a kill takes its collection workers too), its output
    in files beside the run."""

    def __init__(self, folder: Path, args: Sequence[str], env: dict[str, str] | None = None) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.out, self.err = folder / "stdout.txt", folder / "stderr.txt"
        with self.out.open("w") as out, self.err.open("w") as err:
            self.process = subprocess.Popen([sys.executable, "run.py", *args], cwd=ROOT, stdout=out, stderr=err,
                                            env={**os.environ, **(env or {})}, start_new_session=True)

    def wait(self, timeout: float = 1800) -> int:
        return self.process.wait(timeout=timeout)

    def kill(self) -> None:
        os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait()

    def errors(self) -> list[str]:
        return [line for line in self.err.read_text().splitlines() if line.startswith("error:")]

    def tracebacks(self) -> int:
        return self.err.read_text().count("Traceback (most recent call last)")


def tracking(folder: Path) -> list[str]:
    return [f"tracking.uri=sqlite:///{folder}/mlflow.db", f"tracking.artifact_root={folder}/artifacts"]


def store_figures(db: Path, uri: str | None = None) -> tuple[str, Counter]:
    """SQLite's own integrity check of the MLflow store, and its runs by status, read through MLflow at `uri`
    (the store itself, or the server in front of it): every run's params, metrics and artifact list, so the
    store is readable, not only openable."""
    import mlflow

    with sqlite3.connect(db) as connection:
        integrity = connection.execute("PRAGMA integrity_check").fetchone()[0]
    client = mlflow.MlflowClient(uri or f"sqlite:///{db}")
    runs = client.search_runs([e.experiment_id for e in client.search_experiments()], max_results=10000)
    for run in runs:
        client.list_artifacts(run.info.run_id)
    return integrity, Counter(run.info.status for run in runs)


def same(a: Path, b: Path) -> bool:
    try:
        pd.testing.assert_frame_equal(pd.read_parquet(a), pd.read_parquet(b), check_exact=True)
    except (AssertionError, OSError):
        return False
    return True


def markdown(rows: list[dict[str, object]]) -> str:
    lines = [list(rows[0]), ["---"] * len(rows[0]), *([str(v) for v in row.values()] for row in rows)]
    return "\n".join("| " + " | ".join(map(str, line)) + " |" for line in lines)


def log_time(text: str) -> datetime:
    return datetime.strptime(text, "%Y-%m-%d %H:%M:%S,%f")


# -- many jobs at once -------------------------------------------------------------------------------
def many_jobs(args: argparse.Namespace) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="reliability-many-"))
    sweep = [f"seed=range(0,{args.jobs})", "stage=collect", "debug=small", f"collect.num_grasps={args.grasps}",
             f"executor.workers={args.workers}", "hydra/launcher=joblib",
             *([f"hydra.launcher.n_jobs={args.parallel}"] if args.parallel else [])]
    print(f"command: python run.py -m {' '.join(sweep)} (tracking.uri=sqlite:///<fresh dir>/mlflow.db)")
    started = time.perf_counter()
    job = Job(tmp, ["-m", *sweep, "collect.progress=false", *tracking(tmp), f"paths.outputs={tmp}/outputs",
                    f"hydra.sweep.dir={tmp}/sweep"])
    status = job.wait()
    wall = time.perf_counter() - started
    integrity, statuses = store_figures(tmp / "mlflow.db")
    import mlflow

    client = mlflow.MlflowClient(f"sqlite:///{tmp}/mlflow.db")
    runs = client.search_runs([client.get_experiment_by_name("graspexp").experiment_id], max_results=10000)
    parents = [r for r in runs if "mlflow.parentRunId" not in r.data.tags]
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    under = {r.data.tags["mlflow.parentRunId"] for r in children}
    outcomes = Counter(o for path in sorted((tmp / "sweep").glob("*/dataset.parquet"))
                       for o in pd.read_parquet(path)["outcome"])
    print(f"exit status {status}; {len(job.errors())} error lines, {job.tracebacks()} tracebacks; {wall:.0f} s")
    print(f"runs: {len(parents)} parent ({', '.join(r.info.status for r in parents)}), {len(children)} children "
          f"under {len(under)} parent(s): {dict(Counter(r.info.status for r in children))}")
    print(f"grasps: {sum(outcomes.values())} in {len(list((tmp / 'sweep').glob('*/dataset.parquet')))} datasets, "
          f"{outcomes.get('failed', 0)} failed; outcomes {dict(outcomes)}")
    print(f"store: integrity_check {integrity}; runs by status {dict(statuses)}")
    shutil.rmtree(tmp, ignore_errors=True)


# -- SIGKILL at random points, then resume -----------------------------------------------------------
def stage_windows(log: str) -> dict[str, float]:
    """Seconds each stage of an uninterrupted run took, from its run.log (a stage ends where the next one
    starts; the last where the log ends)."""
    starts = [(m["stage"], log_time(m["time"])) for m in STAGE_LINE.finditer(log)]
    end = log_time(LOG_TIME.findall(log)[-1])
    return {stage: ((starts[i + 1][1] if i + 1 < len(starts) else end) - start).total_seconds()
            for i, (stage, start) in enumerate(starts)}


def stage_now(log: Path) -> str | None:
    found = STAGE_LINE.findall(log.read_text()) if log.exists() else []
    return found[-1][1] if found else None


def kill_in(job: Job, log: Path, stage: str, delay: float, timeout: float = 900) -> str | None:
    """SIGKILL the run `delay` s into `stage`, or as soon as a later stage starts if that comes first; the
    stage it was in, or None if the run ended before."""
    deadline = time.monotonic() + timeout
    while stage_now(log) != stage:
        if job.process.poll() is not None:
            return None
        if time.monotonic() > deadline:
            raise TimeoutError(f"stage {stage} did not start within {timeout:.0f} s")
        time.sleep(0.02)
    until = time.monotonic() + delay
    while time.monotonic() < until and stage_now(log) == stage and job.process.poll() is None:
        time.sleep(0.02)
    if job.process.poll() is not None:
        return None
    job.kill()
    return stage_now(log)


def kills(args: argparse.Namespace) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="reliability-kills-"))
    config = ["stage=all", "debug=small", "gripper=two", "object=cube", f"collect.num_grasps={args.grasps}",
              f"evaluate.num_grasps={args.fresh}", f"executor.workers={args.workers}", "train.repeats=1",
              "classifier.grid=[{n_estimators:[20]}]", "evaluate.importance_repeats=2", *tracking(tmp)]
    print(f"run: python run.py {' '.join(config[:-2])} (one SQLite store for every run); killed with SIGKILL to "
          "its process group, then resumed with the same command plus collect.resume=true")
    reference = tmp / "reference" / "runs" / "whole"
    whole = Job(reference, [*config, f"paths.outputs={tmp / 'reference'}", f"hydra.run.dir={reference}"])
    if whole.wait() != 0:
        raise SystemExit(f"the uninterrupted run failed: {whole.err.read_text()[-2000:]}")
    windows = stage_windows((reference / "run.log").read_text())
    print("uninterrupted run: " + ", ".join(f"{stage} {seconds:.1f} s" for stage, seconds in windows.items()))
    rng = random.Random(args.seed)
    rows: list[dict[str, object]] = []
    per_stage = Counter()
    for attempt in range(1, 4 * args.kills):
        if len(rows) >= args.kills and min(per_stage[stage] for stage in STAGES) >= args.kills // len(STAGES):
            break
        stage = min(STAGES, key=lambda name: per_stage[name])  # the stage with the fewest kills so far
        delay = rng.random() * windows[stage]
        outputs = tmp / f"kill{attempt:02d}"
        killed_dir, resumed_dir = outputs / "runs" / "killed", outputs / "runs" / "resumed"
        killed = Job(killed_dir, [*config, f"paths.outputs={outputs}", f"hydra.run.dir={killed_dir}"])
        running = kill_in(killed, killed_dir / "run.log", stage, delay)
        if running is None:
            continue  # it finished first: not a kill
        per_stage[running] += 1
        chunks = {name: len(list((killed_dir / "chunks" / name).glob("chunk_*.parquet"))) for name in
                  ("collect", "evaluate")}
        resumed = Job(resumed_dir, [*config, f"paths.outputs={outputs}", f"hydra.run.dir={resumed_dir}",
                                    "collect.resume=true"])
        status = resumed.wait()
        rows.append({"kill": len(rows) + 1, "stage": running, "s into it": f"{delay:.1f}",
                     "chunks kept (collect + evaluate)": f"{chunks['collect']} + {chunks['evaluate']}",
                     "resume exit": status,
                     "dataset equal": same(resumed_dir / "dataset.parquet", reference / "dataset.parquet"),
                     "evaluation equal": same(resumed_dir / "evaluation.parquet", reference / "evaluation.parquet"),
                     "error lines": len(resumed.errors()) + resumed.tracebacks()})
        print(" ".join(f"{key}: {value};" for key, value in rows[-1].items()))
    integrity, statuses = store_figures(tmp / "mlflow.db")
    print(markdown(rows))
    equal = [sum(bool(row[key]) for row in rows) for key in ("dataset equal", "evaluation equal")]
    print(f"kills by stage {dict(per_stage)}; datasets equal {equal[0]}/{len(rows)}, evaluations equal "
          f"{equal[1]}/{len(rows)}; resumes exiting 0: {sum(row['resume exit'] == 0 for row in rows)}/{len(rows)}")
    print(f"store: integrity_check {integrity}; runs by status {dict(statuses)} (a killed run stays RUNNING)")
    shutil.rmtree(tmp, ignore_errors=True)


# -- the tracking server stopped mid-sweep -----------------------------------------------------------
class Server:
    """A real `mlflow server` (SQLite backend, artifacts served by it) on a fixed port, so it can come back
    where its clients look for it."""

    def __init__(self, root: Path, port: int) -> None:
        self.root, self.uri = root, f"http://127.0.0.1:{port}"
        self.process: subprocess.Popen | None = None

    def start(self, timeout: float = 180) -> float:
        """Start it and return the seconds until it answered."""
        started = time.monotonic()
        command = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", f"sqlite:///{self.root}/mlflow.db",
                   "--artifacts-destination", str(self.root / "artifacts"), "--host", "127.0.0.1",
                   "--port", self.uri.rsplit(":", 1)[1], "--workers", "1"]
        env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
        with (self.root / "server.log").open("a") as log:
            self.process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env,
                                            start_new_session=True)
        while time.monotonic() - started < timeout:
            try:
                urllib.request.urlopen(f"{self.uri}/health", timeout=1).close()
                return time.monotonic() - started
            except OSError:
                time.sleep(0.25)
        raise TimeoutError(f"mlflow server not up after {timeout:.0f} s")

    def stop(self) -> None:
        """SIGTERM to its process group (the server and its uvicorn worker), as an operator stops it."""
        assert self.process is not None
        os.killpg(self.process.pid, signal.SIGTERM)
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def grasps_on_disk(sweep: Path) -> int:
    return sum(len(pd.read_parquet(path, columns=["grasp_id"])) for path in sweep.glob("*/chunks/collect/chunk_*"))


def server(args: argparse.Namespace) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="reliability-server-"))
    (tmp / "server").mkdir()
    sweep = [f"seed=range(0,{args.jobs})", "stage=collect", "debug=small", "gripper=two", "object=cube",
             f"collect.num_grasps={args.grasps}"]
    total = args.jobs * args.grasps
    reference = tmp / "reference"
    if Job(reference, ["-m", *sweep, "tracking.enabled=false", f"hydra.sweep.dir={reference}"]).wait() != 0:
        raise SystemExit("the reference sweep failed")
    host = Server(tmp / "server", free_port())
    host.start()
    for name, env in (("MLflow's default retries", {}), ("fail fast", FAIL_FAST)):
        outputs = tmp / name.replace(" ", "-").replace("'", "")
        first = outputs / "multirun" / "first"
        prefix = "".join(f"{key}={value} " for key, value in env.items())
        print(f"\n{name}: {prefix}python run.py -m {' '.join(sweep)} tracking.uri={host.uri}")
        job = Job(outputs, ["-m", *sweep, f"tracking.uri={host.uri}", f"paths.outputs={outputs}",
                            f"hydra.sweep.dir={first}"], env)
        target = first / f"{args.stop_job}_two-cube" / "chunks" / "collect"
        while len(list(target.glob("chunk_*.parquet"))) < 2:
            if job.process.poll() is not None:
                raise SystemExit(f"the sweep ended before job {args.stop_job} wrote two chunks")
            time.sleep(0.05)
        stopped = time.monotonic()
        host.stop()
        at_stop = grasps_on_disk(first)
        time.sleep(args.outage)
        restart = host.start()
        print(f"server stopped (SIGTERM) in job {args.stop_job} with {at_stop} grasps on disk; back "
              f"{time.monotonic() - stopped:.0f} s later ({restart:.0f} s of that its start-up)")
        status = job.wait()
        kept = grasps_on_disk(first)
        print(f"sweep exit status {status}; {kept} of {total} grasps on disk; {job.tracebacks()} tracebacks; "
              f"{len(job.errors())} error lines:")
        for line in job.errors():
            print(f"  {line}")
        final = first
        if status != 0:
            final = outputs / "multirun" / "resumed"
            again = Job(outputs / "resume", ["-m", *sweep, f"tracking.uri={host.uri}", f"paths.outputs={outputs}",
                                             f"hydra.sweep.dir={final}", "collect.resume=true"], env)
            status = again.wait()
            log = "".join(path.read_text() for path in sorted(final.glob("*/run.log")))
            reused = sum(int(n) for n in re.findall(r"resuming: (\d+) of", log))
            print(f"resumed with the same command plus collect.resume=true: exit status {status}, "
                  f"{len(again.errors())} error lines; {reused} grasps reused, {total - reused} simulated; "
                  f"lost (on disk but simulated again): {kept - reused}")
        equal = sum(same(path, final / path.parent.name / "dataset.parquet")
                    for path in sorted(reference.glob("*/dataset.parquet")))
        print(f"datasets equal to an uninterrupted sweep's: {equal}/{args.jobs}")
    integrity, statuses = store_figures(tmp / "server" / "mlflow.db", host.uri)
    host.stop()
    print(f"\nserver store: integrity_check {integrity}; runs by status {dict(statuses)} (a run that lost its "
          "server stays RUNNING)")
    shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    many = commands.add_parser("many-jobs", help="a joblib sweep of many jobs into one fresh SQLite store")
    many.add_argument("--jobs", type=int, default=16)
    many.add_argument("--grasps", type=int, default=10, help="collect.num_grasps per job")
    many.add_argument("--workers", type=int, default=2,
                      help="executor.workers: each job's own pool, started inside a joblib worker")
    many.add_argument("--parallel", type=int, default=None,
                      help="hydra.launcher.n_jobs (default: the launcher's, one job per core)")
    kill = commands.add_parser("kills", help="SIGKILL at random points of collect, train and evaluate, then resume")
    kill.add_argument("--kills", type=int, default=10, help="kills (taking turns: collect, train, evaluate)")
    kill.add_argument("--grasps", type=int, default=30, help="collect.num_grasps")
    kill.add_argument("--fresh", type=int, default=10, help="evaluate.num_grasps")
    kill.add_argument("--workers", type=int, default=1, help="executor.workers")
    kill.add_argument("--seed", type=int, default=0, help="seeds the kill points")
    serve = commands.add_parser("server", help="the tracking server stopped mid-sweep, then restarted")
    serve.add_argument("--jobs", type=int, default=3)
    serve.add_argument("--grasps", type=int, default=40, help="collect.num_grasps per job")
    serve.add_argument("--stop-job", type=int, default=1, help="the server stops once this job has two chunks")
    serve.add_argument("--outage", type=float, default=20.0, help="seconds the server stays down")
    args = parser.parse_args()
    sys.stdout.reconfigure(line_buffering=True)  # progress lines as they come, also into a file
    print_machine()
    print(f"date: {datetime.now():%Y-%m-%d %H:%M}")
    {"many-jobs": many_jobs, "kills": kills, "server": server}[args.command](args)


if __name__ == "__main__":
    main()

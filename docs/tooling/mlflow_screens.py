"""Screenshots of the MLflow UI on a store, as a person first sees it: the runs list, the chart view, the
compare view of the newest sweep's jobs and the sweep's parent run. Tooling for the docs, not part of graspexp:
it needs Debian's chromium (apt-get install chromium) and playwright-core (npm install playwright-core).

    python docs/tooling/mlflow_screens.py sqlite:///outputs/mlflow.db /tmp/screens --node-path node_modules

Starts `mlflow server` on 127.0.0.1 in its own session, takes the screenshots with headless Chromium
(screens.cjs) and stops the server's whole session again.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from pathlib import Path

import mlflow

SCREENS = Path(__file__).with_name("screens.cjs")
EXPANDERS = ['[aria-label*="xpand"]', '[data-testid*="expand"]', '[title*="xpand"]']  # a parent run's unfold button


def wait_until_up(url: str, server: subprocess.Popen, timeout: float = 600.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise SystemExit(f"mlflow server exited with {server.returncode}")
        try:
            urllib.request.urlopen(f"{url}/health", timeout=2).close()
            return
        except OSError:
            time.sleep(1.0)
    raise SystemExit(f"mlflow server not up after {timeout:.0f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store", help="the tracking store, e.g. sqlite:///outputs/mlflow.db")
    parser.add_argument("out", type=Path, help="folder for the PNGs")
    parser.add_argument("--port", type=int, default=5077)
    parser.add_argument("--experiment", default="graspexp")
    parser.add_argument("--prefix", default="", help="a prefix for the PNG names (before_, after_)")
    parser.add_argument("--node-path", default="node_modules",
                        help="the node_modules folder holding playwright-core (npm install playwright-core)")
    args = parser.parse_args()
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(1))  # through `finally`: the server is stopped
    args.out.mkdir(parents=True, exist_ok=True)
    client = mlflow.MlflowClient(args.store)
    experiment = client.get_experiment_by_name(args.experiment).experiment_id
    runs = client.search_runs([experiment], order_by=["attributes.start_time DESC"])
    parent = next(run for run in runs if "sweep.dir" in run.data.tags)
    children = [run.info.run_id for run in runs if run.data.tags.get("mlflow.parentRunId") == parent.info.run_id]
    url = f"http://127.0.0.1:{args.port}"
    log = open(args.out / "mlflow_server.log", "w")
    server = subprocess.Popen(["mlflow", "server", "--backend-store-uri", args.store, "--host", "127.0.0.1",
                               "--port", str(args.port), "--workers", "1"], stdout=log, stderr=subprocess.STDOUT,
                              start_new_session=True)
    query = urllib.parse.urlencode({"runs": json.dumps(children), "experiments": json.dumps([experiment])})
    runs_page = f"{url}/#/experiments/{experiment}/runs"
    name = parent.info.run_name
    shots = [
        {"url": runs_page, "path": str(args.out / f"{args.prefix}runs.png"), "wait_for": name},
        {"url": f"{runs_page}?compareRunsMode=CHART", "path": str(args.out / f"{args.prefix}chart.png"),
         "wait_for": name},
        {"url": f"{runs_page}?compareRunsMode=CHART", "path": str(args.out / f"{args.prefix}chart_expanded.png"),
         "wait_for": name, "click_selector": EXPANDERS},
        {"url": f"{url}/#/compare-runs?{query}", "path": str(args.out / f"{args.prefix}compare.png"), "height": 1400,
         "wait_for": "Parameters", "full_page": True},
        {"url": f"{runs_page.rsplit('/', 1)[0]}/runs/{parent.info.run_id}",
         "path": str(args.out / f"{args.prefix}parent.png"), "wait_for": name},
    ]
    spec = args.out / "shots.json"
    spec.write_text(json.dumps(shots))
    try:
        wait_until_up(url, server)
        subprocess.run(["node", str(SCREENS), str(spec)], check=True, timeout=1800,
                       env={**os.environ, "NODE_PATH": args.node_path})
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=60)


if __name__ == "__main__":
    main()

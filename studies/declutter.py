"""The declutter benchmark as the preset runs it, and its table. Feeds docs/results.md, "Clearing a table (issue
40)".

`python run.py experiment=clutter seed=S` into OUT/seed_S (its MLflow store OUT/mlflow.db): per hand (Franka, PR2)
and table (packed, pile), a geometry model trained on one noisy side view of each of 100 tables of training objects,
20 candidates each tried among the table's neighbours, then 100 tables of 5 test objects cleared by it, by the
sampler's random candidate and by the highest-point rule. With `--training tables,objects` also the preset with
`collect.tables=0` into OUT/seed_S_objects: the model trained on the training objects alone (20 candidates on one
view of each), on the same test tables (the random and highest rows of those are resumed, the same rounds). Then one
table of GSR and DR per hand, table, training and planner, from each job's metrics.json, for every seed given.

    python -m studies.declutter --out /tmp/declutter --seeds 0,1 --training tables,objects   # as in the docs
    python -m studies.declutter --out /tmp/declutter_small --seeds 0 debug=small   # a look
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from benchmarks.lab import print_machine, run_job

FIGURES = ("gsr", "dr", "grasps", "objects")


TRAINING = {"tables": ("", []), "objects": ("_objects", ["collect.tables=0"])}  # sweep suffix, overrides


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--training", default="tables", help=f"what the models train on: {', '.join(TRAINING)}")
    parser.add_argument("overrides", nargs="*", help="more overrides for the preset")
    args = parser.parse_args()
    print_machine()
    found: dict[tuple[str, str, str, str], dict[str, dict[str, float]]] = {}  # by seed: baselines meet the same rounds
    for seed in args.seeds.split(","):
        for training in args.training.split(","):
            suffix, chosen = TRAINING[training]
            sweep = args.out / f"seed_{seed}{suffix}"
            if not any(sweep.glob("*/metrics.json")):
                run_job(["experiment=clutter", f"seed={seed}", f"hydra.sweep.dir={sweep}", f"paths.multirun={args.out}",
                         f"tracking.uri=sqlite:///{args.out}/mlflow.db", f"tracking.artifact_root={args.out}/artifacts",
                         *chosen, *args.overrides])
            for metrics in sorted(sweep.glob("*/metrics.json")):
                values = json.loads(metrics.read_text())
                config = (metrics.parent / ".hydra" / "overrides.yaml").read_text()
                hand = next(line.split("=")[1] for line in config.splitlines() if "gripper=" in line)
                table = next(line.split("=")[1] for line in config.splitlines() if "scene=" in line)
                for planner in ("model", "random", "highest"):
                    if f"declutter/{planner}_gsr" in values:
                        key = (hand, table, training if planner == "model" else "", planner)
                        found.setdefault(key, {})[seed] = {k: values[f"declutter/{planner}_{k}"] for k in FIGURES}
    print(f"\nseeds {args.seeds}: mean (spread: min-max over seeds)")
    print("| hand | table | model trained on | planner | GSR | DR | grasps | objects |")
    print("|---|---|---|---|---:|---:|---:|---:|")
    for (hand, table, training, planner), by_seed in found.items():
        cells = []
        for key in FIGURES:
            values = [run[key] for run in by_seed.values()]
            spread = f" ({min(values):.3f}-{max(values):.3f})" if len(values) > 1 and key in ("gsr", "dr") else ""
            cells.append(f"{np.mean(values):.3f}{spread}" if key in ("gsr", "dr") else f"{np.mean(values):.0f}")
        print(f"| {hand} | {table} | {training} | {planner} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

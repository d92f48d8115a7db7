"""Training benchmark (issue 15): what the train stage's held-out estimate and final model cost per dataset, and
whether making them cheaper moved the figures. Feeds docs/benchmarks.md, "Training".

For each dataset (`G-O/dataset.parquet` under `--datasets`: 250 grasps collected by `python run.py
stage=collect gripper=G object=O tracking.enabled=false hydra.run.dir=outputs/seed_datasets/G-O`) and each
grid (`seed_report`: the report's four forest settings, classifier=random_forest_report; `quickstart`: the default
classifier's grid), it trains as the train stage does (`train_classifier` with the composed config's settings) and
prints the wall and CPU seconds (this process and its worker processes; the first dataset's include starting the
pool, as a job's first training does) and the held-out accuracy, balanced accuracy and ROC AUC (mean +- std
over the passes).

`--save FILE` writes the figures as JSON; `--before FILE` compares with figures saved earlier, typically by
the code before a change (run this script with that code first on PYTHONPATH), and checks that every held-out
mean and std moved by less than the std before. Extra `train.*` overrides go after `--`:

    PYTHONPATH=/path/to/old/src python -m benchmarks.train --save before.json
    python -m benchmarks.train --before before.json
    python -m benchmarks.train --grids quickstart -- train.n_jobs=1
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime
from pathlib import Path

from benchmarks.lab import SEED_COMBOS, Load, Timed, combination, print_machine

GRIDS = {"seed_report": ["classifier=random_forest_report"], "quickstart": []}
FIGURES = ["accuracy", "balanced_accuracy", "roc_auc"]
TARGET_WALL = 3.0  # s per 250-row dataset on 2 cores


def train_once(dataset: Path, grid: str, overrides: list[str]) -> dict:
    """Train on one dataset as the train stage would: the timings, the held-out figures and the final choice."""
    import pandas as pd

    from graspexp.core.clock import Clock
    from graspexp.learn.registries import CLASSIFIERS, FEATURES
    from graspexp.learn.training import train_classifier

    settings = combination(dataset.parent.name, [*GRIDS[grid], *overrides]).settings
    df = pd.read_parquet(dataset)
    tunable = CLASSIFIERS.build(settings.classifier, features=FEATURES.build(settings.features), seed=settings.seed)
    with Clock() as clock:  # this process and its worker processes (joblib's outlive the call)
        result = train_classifier(df, tunable, settings.train, settings.seed)
    timed = Timed(clock.wall, clock.cpu)
    held_out = {f"{name}_{stat}": result.metrics[f"{name}_{stat}"] for name in FIGURES for stat in ("mean", "std")}
    return {"wall": timed.wall, "cpu": timed.cpu, "rows": int(result.metrics["rows"]), **held_out,
            "best_params": {key: str(value) for key, value in result.best_params.items()}}


def moved(before: dict, after: dict) -> list[str]:
    """The held-out means and stds that moved by as much as the std before, or more."""
    bad = []
    for name in FIGURES:
        allowed = before[f"{name}_std"]
        for stat in ("mean", "std"):
            change = abs(after[f"{name}_{stat}"] - before[f"{name}_{stat}"])
            if change >= allowed and change > 0:
                bad.append(f"{name}_{stat} moved {change:.4f} >= std {allowed:.4f}")
    return bad


def figure(row: dict, name: str) -> str:
    return f"{row[f'{name}_mean']:.3f} +- {row[f'{name}_std']:.3f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--datasets", type=Path, default=Path("outputs/seed_datasets"),
                        help="folder holding G-O/dataset.parquet for each combination")
    parser.add_argument("--combos", default=",".join(SEED_COMBOS))
    parser.add_argument("--grids", default=",".join(GRIDS), help="seed_report, quickstart or both")
    parser.add_argument("--save", type=Path, help="write the figures to this JSON file")
    parser.add_argument("--before", type=Path, help="figures saved earlier to compare with")
    parser.add_argument("overrides", nargs="*", help="config overrides (after --), e.g. train.n_jobs=1")
    args = parser.parse_args()
    import graspexp

    print(f"{datetime.now():%Y-%m-%d %H:%M}, graspexp from {Path(graspexp.__file__).parent}")
    print_machine()
    before = json.loads(args.before.read_text()) if args.before else {}
    figures: dict[str, dict] = {}
    failures: list[str] = []
    load = Load()
    for grid in args.grids.split(","):
        for combo in args.combos.split(","):
            key = f"{grid}/{combo}"
            row = figures[key] = train_once(args.datasets / combo / "dataset.parquet", grid, args.overrides)
            line = (f"{key:24s} {row['rows']} rows: wall {row['wall']:6.2f} s, CPU {row['cpu']:6.2f} s; "
                    + ", ".join(f"{name} {figure(row, name)}" for name in FIGURES) + f"; final {row['best_params']}")
            print(line, flush=True)
            if key in before:
                was = before[key]
                bad = moved(was, row)
                failures += [f"{key}: {b}" for b in bad]
                print(f"{'':24s} before: wall {was['wall']:6.2f} s, CPU {was['cpu']:6.2f} s; "
                      + ", ".join(f"{name} {figure(was, name)}" for name in FIGURES)
                      + f"; final {was['best_params']}; x{was['wall'] / row['wall']:.1f} wall, "
                      f"x{was['cpu'] / row['cpu']:.1f} CPU; {'MOVED: ' + '; '.join(bad) if bad else 'within std'}")
    print(f"others took {100 * load.others_share():.0f} % of the machine's CPU meanwhile")
    for grid in args.grids.split(","):
        rows = [figures[key] for key in figures if key.startswith(f"{grid}/")]
        wall = max(row["wall"] for row in rows)
        print(f"{grid}: slowest dataset {wall:.2f} s wall (target {TARGET_WALL:.0f} s), "
              f"mean CPU {sum(row['cpu'] for row in rows) / len(rows):.2f} s")
    if args.save:
        args.save.write_text(json.dumps(figures, indent=2))
    if failures:
        print("held-out figures moved by their std or more:\n  " + "\n  ".join(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

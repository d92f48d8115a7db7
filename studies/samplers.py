"""The samplers' table: success rate, coverage and the learned model's figures per sampler. Feeds docs/samplers.md,
"Measured".

Each cell is a real `python run.py stage=all gripper=G object=O sampler=S` (250 grasps, seed 0, 400 fresh
candidates of the same sampler, `executor.workers=1 train.n_jobs=1`, tracked to `--out`/mlflow.db), one at a
time: every cell's collection first (`stage=collect`: success rate and coverage), then its model (`stage=all`,
the collection resumed from its chunks). The table reads the evaluation of the final model, which is the same
whatever the held-out scheme, so each cell takes one held-out split (`train.scheme=splits train.splits=1`, 26
fits instead of 208). A finished job is not run again and an unfinished one resumes its chunks, so an
interrupted table picks up where it stopped; a cell without a model shows n/a. Coverage is computed afterwards: the
reference of a gripper and object is the union of the successful grasps every sampler collected there
(graspexp.learn.coverage, epsilon 15).

    nice -n 10 python -m studies.samplers --out /work/scratch/samplers
    nice -n 10 python -m studies.samplers --out DIR --models antipodal   # every collection, one column's models

It prints the machine line first and a markdown table at the end.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from benchmarks.lab import print_machine, run_job

SAMPLERS = ["hemisphere", "antipodal", "surface_normal"]
# the parallel jaws on the duck and the mug first (the comparison the issue asks about), then the rest
PAIRS = [("two", "duck"), ("two", "mug"), ("panda", "duck"), ("panda", "mug"), ("two", "cube"), ("panda", "cube"),
         ("two", "bunny"), ("panda", "bunny"), ("three", "duck"), ("three", "mug"), ("three", "cube"),
         ("three", "bunny")]


def run_cell(out: Path, stage: str, sampler: str, gripper: str, obj: str) -> None:
    """One cell's job of `stage` (collect, or all), unless its run directory has what that stage leaves; the
    chunks of an earlier job of the cell are resumed. A cell whose dataset cannot be trained on (too few grasps
    of one label) gets no model; any other failure stops the table."""
    run_dir = out / "runs" / f"{sampler}-{gripper}-{obj}"
    metrics = run_dir / "metrics.json"
    if (run_dir / "dataset.parquet").is_file() if stage == "collect" else \
            metrics.is_file() and "eval/roc_auc" in json.loads(metrics.read_text()):
        return
    start = time.perf_counter()
    done = run_job([f"stage={stage}", f"gripper={gripper}", f"object={obj}", f"sampler={sampler}", "seed=0",
                    "collect.num_grasps=250", "evaluate.num_grasps=400", "executor.workers=1", "train.n_jobs=1",
                    "train.scheme=splits", "train.splits=1", "collect.progress=false",
                    f"paths.outputs={out / 'outputs'}",
                    *([f"collect.resume={run_dir}"] if (run_dir / "chunks").is_dir() else []),
                    f"tracking.uri=sqlite:///{out / 'mlflow.db'}", f"tracking.artifact_root={out / 'mlartifacts'}",
                    "tracking.experiment=samplers", f"hydra.run.dir={run_dir}"],
                   allowed=(0, 2) if stage == "all" else (0,))
    if done.returncode == 2:  # a config error of this cell's training (one label too rare to train): n/a
        error = next((line for line in done.stderr.splitlines() if line.startswith("error:")), done.stderr.strip())
        print(f"{stage:>7} {sampler:>14} {gripper:>5} {obj:>5}: no model, {error}", flush=True)
        return
    print(f"{stage:>7} {sampler:>14} {gripper:>5} {obj:>5}: {time.perf_counter() - start:.0f} s", flush=True)


def figure(metrics: dict, key: str, digits: str) -> str:
    return format(metrics[key], digits) if key in metrics else "n/a"


def main() -> None:
    import pandas as pd

    from graspexp.learn.coverage import coverage

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder of the runs and the MLflow store")
    parser.add_argument("--samplers", nargs="*", default=SAMPLERS)
    parser.add_argument("--models", nargs="*", default=None, metavar="SAMPLER",
                        help="the samplers whose cells also get their model (default: all of --samplers); the "
                             "others' collections still feed coverage")
    parser.add_argument("--pairs", nargs="*", default=[f"{g}:{o}" for g, o in PAIRS], metavar="GRIPPER:OBJECT")
    parser.add_argument("--table", action="store_true", help="run nothing: the table of the finished cells")
    args = parser.parse_args()
    print_machine()
    args.out.mkdir(parents=True, exist_ok=True)
    pairs = [tuple(pair.split(":", 1)) for pair in args.pairs]
    if not args.table:  # every collection first (success and coverage), then the models, each in the order of
        # PAIRS with the hemisphere and antipodal before surface_normal: what the issue asks first comes first
        first = [s for s in args.samplers if s != "surface_normal"]
        models = args.samplers if args.models is None else args.models
        for stage in ("collect", "all"):
            for samplers in (first, [s for s in args.samplers if s not in first]):
                for gripper, obj in pairs:
                    for sampler in samplers:
                        if stage == "collect" or sampler in models:
                            run_cell(args.out, stage, sampler, gripper, obj)
    print("\n| gripper | object | sampler | success (250) | coverage | fresh success (400) | balanced accuracy | "
          "ROC AUC |")
    print("|---|---|---|---|---|---|---|---|")
    for gripper, obj in pairs:
        runs = {s: args.out / "runs" / f"{s}-{gripper}-{obj}" for s in args.samplers}
        runs = {s: run_dir for s, run_dir in runs.items() if (run_dir / "dataset.parquet").is_file()}
        datasets = {s: pd.read_parquet(run_dir / "dataset.parquet") for s, run_dir in runs.items()}
        reference = pd.concat(datasets.values(), ignore_index=True) if datasets else None  # the finished samplers'
        for sampler, run_dir in runs.items():
            m = json.loads((run_dir / "metrics.json").read_text())
            print(f"| {gripper} | {obj} | {sampler} | {m['collect/success_rate']:.1%} | "
                  f"{coverage(datasets[sampler], reference):.1%} | {figure(m, 'eval/success_rate', '.1%')} | "
                  f"{figure(m, 'eval/balanced_accuracy', '.3f')} | {figure(m, 'eval/roc_auc', '.3f')} |", flush=True)


if __name__ == "__main__":
    main()

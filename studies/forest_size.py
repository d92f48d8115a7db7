"""How many trees the default forest needs on the seed study's datasets (issue 27): the held-out estimate and the
fresh grasps' figures for each forest size, over several training seeds, beside its CPU seconds. Feeds
docs/benchmarks.md, "Training".

`SWEEP` is a finished `python run.py experiment=seed_report` sweep directory (its jobs' dataset.parquet and
evaluation.parquet: 250 collected and 100 fresh grasps each). Each size trains as the train stage does, in this
process (`train.n_jobs=1`), with seeds 0 to `--seeds` - 1 (the seed picks the folds and the trees, not the
grasps), and scores the fresh grasps' recorded poses.

    python -m studies.forest_size outputs/multirun/<time> --sizes 100 50 30 --seeds 3
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from benchmarks.lab import combination, print_machine


def combo(sweep_job: Path) -> str:
    """A sweep job folder's `gripper-object` (`<number>_<gripper>-<object>`)."""
    return sweep_job.name.split("_", 1)[1]


def figures(sweep_job: Path, trees: int, seed: int) -> dict[str, float]:
    import pandas as pd
    from sklearn.metrics import balanced_accuracy_score, roc_auc_score

    from graspexp.learn.evaluation import success_probability
    from graspexp.learn.registries import CLASSIFIERS, FEATURES
    from graspexp.learn.training import train_classifier

    built = combination(combo(sweep_job), [f"seed={seed}", "train.n_jobs=1", f"classifier.params.n_estimators={trees}"])
    s = built.settings
    features = FEATURES.build(s.features, hand=built.gripper.geometry, rest_rpy=built.rest_rpy)
    dataset, fresh = (pd.read_parquet(sweep_job / f"{name}.parquet") for name in ("dataset", "evaluation"))
    started = time.process_time()
    result = train_classifier(dataset, CLASSIFIERS.build(s.classifier, features=features, seed=seed), s.train, seed)
    cpu = time.process_time() - started
    truth = fresh["label"].astype(bool)
    return {"cpu": cpu, "cv_balanced": result.metrics["balanced_accuracy_mean"],
            "cv_balanced_std": result.metrics["balanced_accuracy_std"], "cv_roc_auc": result.metrics["roc_auc_mean"],
            "fresh_balanced": balanced_accuracy_score(truth, result.model.predict(fresh)),
            "fresh_roc_auc": roc_auc_score(truth, success_probability(result.model, fresh))}


def main() -> None:
    import pandas as pd

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep", type=Path, help="an experiment=seed_report sweep directory")
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 50, 30], help="trees per forest")
    parser.add_argument("--seeds", type=int, default=3, help="training seeds per size")
    args = parser.parse_args()
    print_machine()
    print("| job | trees | CPU s | held-out balanced accuracy (std) | held-out ROC AUC | fresh balanced accuracy "
          "(min-max over seeds) | fresh ROC AUC (min-max) |\n|---|---|---|---|---|---|---|")
    for job in sorted(path for path in args.sweep.iterdir() if (path / "evaluation.parquet").is_file()):
        for trees in args.sizes:
            runs = pd.DataFrame([figures(job, trees, seed) for seed in range(args.seeds)])
            mean, low, high = runs.mean(), runs.min(), runs.max()
            print(f"| {combo(job)} | {trees} | {mean['cpu']:.1f} | {mean['cv_balanced']:.3f} "
                  f"({mean['cv_balanced_std']:.3f}) | {mean['cv_roc_auc']:.3f} | "
                  f"{low['fresh_balanced']:.3f}-{high['fresh_balanced']:.3f} | "
                  f"{low['fresh_roc_auc']:.3f}-{high['fresh_roc_auc']:.3f} |", flush=True)


if __name__ == "__main__":
    main()

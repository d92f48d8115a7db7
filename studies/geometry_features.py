"""Which parts of the geometry features carry the signal. Feeds docs/results.md, "Novel objects (issue 26)".

Reads a finished novel-object run (experiment=novel_objects: its dataset.parquet of training objects and
evaluation.parquet of held-out ones, each beside its surfaces/), refits the run's classifier with its tuned
parameters on variants of the feature set (the scalars alone, the images alone, both; at two image resolutions;
the pose-only rotation set) and scores each on the held-out objects' fresh grasps as evaluation does: ROC AUC,
top-1 success and top-1 over the oracle's objects (ranked by the recorded poses: the expected ones are not in
evaluation.parquet). The label is the trial's success. Nothing is simulated.

    python -m studies.geometry_features outputs/multirun/<sweep>/0_panda-random_set
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd
from benchmarks.lab import print_machine
from omegaconf import OmegaConf

VARIANTS = {
    "scalars and 6 x 6 images (the default)": {"type": "geometry"},
    "scalars alone": {"type": "geometry", "images": False},
    "scalars and 4 x 4 images": {"type": "geometry", "resolution": 4},
    "scalars and 8 x 8 images": {"type": "geometry", "resolution": 8},
    "pose only (rotation)": {"type": "rotation"},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the run directory of one hand's novel-object job")
    args = parser.parse_args()
    from sklearn.base import clone
    from sklearn.pipeline import Pipeline

    from graspexp.dataset import usable_rows
    from graspexp.learn.evaluation import per_object, success_probability
    from graspexp.learn.geometry import load_surfaces, surface_step, with_surface_columns
    from graspexp.learn.metrics import roc_auc
    from graspexp.learn.models import load_model, model_pipeline
    from graspexp.learn.registries import FEATURES
    from graspexp.stages.surfaces import without_surface_columns

    print_machine()
    model = model_pipeline(load_model(args.run / "model.skops"))
    hand = surface_step(model)  # the hand's geometry, as the run's model holds it
    seed = OmegaConf.load(args.run / ".hydra" / "config.yaml").seed
    train = usable_rows(pd.read_parquet(args.run / "dataset.parquet"))
    fresh = without_surface_columns(pd.read_parquet(args.run / "evaluation.parquet"))
    surfaces = load_surfaces(args.run, sorted(set(train["object"]) | set(fresh["object"])), "run")
    truth = fresh["label"].to_numpy(dtype=bool)
    print(f"{train['object'].nunique()} training objects ({len(train)} grasps), {fresh['object'].nunique()} held-out "
          f"objects ({len(fresh)} grasps); the run's classifier with its tuned parameters, seed {seed}")
    print("| features | columns | ROC AUC | top-1 success | top-1 of the oracle's objects |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, features in VARIANTS.items():
        select = FEATURES.build(features, hand=hand)
        step = surface_step(select)
        fitted_on, scored_on = (rows if step is None else with_surface_columns(rows, step, surfaces)
                                for rows in (train, fresh))
        pipeline = Pipeline([("features", select), *clone(model).steps[1:]]).fit(fitted_on, train["success"])
        probability = success_probability(pipeline, scored_on)
        scored = fresh[["object", "grasp_id"]].assign(label=truth, predicted_probability=probability,
                                                       expected_probability=probability)
        planning, _ = per_object(scored, 10)
        print(f"| {name} | {len(pipeline[0].get_feature_names_out())} | {roc_auc(truth, probability):.3f} | "
              f"{planning['top_1_success']:.3f} | {planning['top_1_success_of_oracle']:.3f} |")

if __name__ == "__main__":
    main()

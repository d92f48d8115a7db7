"""Planning from what a camera sees against planning from the whole surface. Feeds docs/results.md, "Planning from
a camera (issue 39)".

Per hand, with `python run.py` jobs in OUT (each its own run directory and the MLflow store OUT/mlflow.db):

1. `surface`: the novel-object preset (mesh antipodal candidates on --train training objects, a geometry model on
   the full surface and its pose-only baseline, evaluated on --test test objects' fresh mesh candidates);
2. per camera (`side`: one clean side view, `side_dex`: the same with GIGA's noise, its scale calibrated against the
   table, `side_dex_raw`: uncalibrated, `circle`: VGN's six views): the
   collection taken again with collect.resume (no trial runs twice: the camera changes no label) so its views lie
   beside the dataset; a geometry model trained on them (features.source=view, with --occlusion also
   features.occlusion=true: what the camera could not see); evaluated on candidates drawn on the
   test objects' view (sampler=view_antipodal); and the surface model evaluated on the same fresh grasps, reading
   the view (evaluate.source=view): which of the two transfers.

Then one table of ROC AUC, top-1, top-1 over the oracle's objects, the random pick and the pose-only baseline's
top-1, from each evaluation's metrics.json.

    python -m studies.camera_views --out /tmp/views --seed 0                  # as in the docs
    python -m studies.camera_views --out /tmp/pr2 --train 900 --grasps 40 --candidates 40 --hands two \
        --cameras side_dex classifier=hist_gradient_boosting '~classifier.params.n_estimators' \
        'classifier.grid=[{learning_rate:[0.1],max_leaf_nodes:[15]}]'                  # the PR2's target
    python -m studies.camera_views --out /tmp/pr2o --train 900 --grasps 40 --candidates 40 --hands two \
        --cameras side_dex --occlusion train.balance=false classifier=hist_gradient_boosting \
        '~classifier.params.n_estimators' 'classifier.grid=[{learning_rate:[0.1],max_leaf_nodes:[15]}]'  # its cost
    python -m studies.camera_views --out /tmp/views_small --train 6 --test 4 --grasps 10 debug=small   # a look
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from benchmarks.lab import print_machine, run_job

CAMERAS = {"side": ["camera=side"], "side_dex": ["camera=side", "camera.noise=dex"], "circle": ["camera=circle"],
           "side_dex_raw": ["camera=side", "camera.noise=dex", "camera.calibrate=false"]}
FIGURES = {"ROC AUC": "eval/roc_auc", "top-1": "eval/top_1_success", "top-1 of oracle's": "eval/top_1_success_of_oracle",
           "random pick": "eval/base_rate", "pose-only top-1": "eval_baseline/top_1_success"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="the runs' folder")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hands", default="panda,two")
    parser.add_argument("--cameras", default=",".join(CAMERAS))
    parser.add_argument("--train", type=int, default=100, help="training objects")
    parser.add_argument("--test", type=int, default=100, help="test objects")
    parser.add_argument("--grasps", type=int, default=20, help="grasps per training object")
    parser.add_argument("--candidates", type=int, help="fresh candidates per test object (default: --grasps)")
    parser.add_argument("--occlusion", action="store_true", help="the view models read what the camera could not see")
    parser.add_argument("overrides", nargs="*", help="more overrides for every job")
    args = parser.parse_args()
    print_machine()
    store = [f"tracking.uri=sqlite:///{args.out}/mlflow.db", f"tracking.artifact_root={args.out}/artifacts",
             "collect.progress=false", f"seed={args.seed}"]
    table, fresh = [], args.candidates or args.grasps
    for hand in args.hands.split(","):
        common = ["experiment=novel_objects", "hydra.mode=RUN", f"gripper={hand}", f"object.limit={args.train}",
                  f"collect.num_grasps={args.grasps}", f"evaluate.num_grasps={fresh}",
                  f"evaluate.objects={{split: test, limit: {args.test}}}", "evaluate.learning_curve=[]", *store,
                  *args.overrides]
        surface = args.out / f"{hand}_surface"
        _job([*common, f"hydra.run.dir={surface}"], surface)
        table.append((hand, "full surface", "surface", "mesh antipodal", _figures(surface)))
        for camera in args.cameras.split(","):
            views = args.out / f"{hand}_{camera}"
            seen = [*common, *CAMERAS[camera]]
            _job([*seen, "stage=collect", f"collect.resume={surface}", f"hydra.run.dir={views}_data"], views)
            _job([*seen, "stage=train", f"train.dataset={views}_data/dataset.parquet", "features.source=view",
                  *(["features.occlusion=true"] if args.occlusion else []), f"hydra.run.dir={views}_model"], views)
            on_view = [*seen, "stage=evaluate", "sampler=view_antipodal", "evaluate.other_scene=true"]
            _job([*on_view, f"evaluate.model={views}_model/model.skops", f"hydra.run.dir={views}_eval"], views)
            table.append((hand, camera, "view", "view antipodal", _figures(Path(f"{views}_eval"))))
            _job([*on_view, f"evaluate.model={surface}/model.skops", "evaluate.source=view",
                  f"collect.resume={views}_eval", f"hydra.run.dir={views}_transfer"], views)
            table.append((hand, camera, "surface, scored on the view", "view antipodal",
                          _figures(Path(f"{views}_transfer"))))
    print(f"\nseed {args.seed}, {args.train} training objects x {args.grasps} grasps, {args.test} test objects x "
          f"{fresh} candidates")
    print("| hand | camera | trained on | candidates | " + " | ".join(FIGURES) + " |")
    print("|---|---|---|---|" + "---:|" * len(FIGURES))
    for hand, camera, trained, candidates, found in table:
        cells = " | ".join(f"{found[key]:.3f}" if key in found else "n/a" for key in FIGURES.values())
        print(f"| {hand} | {camera} | {trained} | {candidates} | {cells} |")


def _job(overrides: list[str], label: Path) -> None:
    """One run.py job; one whose run directory holds its metrics.json is done, taken as it is (a study goes on)."""
    run = Path(next(o for o in overrides if o.startswith("hydra.run.dir=")).partition("=")[2])
    if (run / "metrics.json").is_file():
        return
    started = time.perf_counter()
    run_job(overrides)
    print(f"{label.name}: {' '.join(o for o in overrides if o.startswith(('stage=', 'camera', 'sampler=')))} "
          f"{time.perf_counter() - started:.0f} s", flush=True)


def _figures(run: Path) -> dict[str, float]:
    return json.loads((run / "metrics.json").read_text())


if __name__ == "__main__":
    main()

"""graspexp: config-driven grasp planning experiments in PyBullet, tracked with MLflow.

For notebooks and scripts beyond the command line:

    from graspexp import load_dataset, load_model, success_probability
    model = load_model("outputs/runs/<run>/model.skops")
    grasps = load_dataset("outputs/runs/<run>/dataset.parquet")
    grasps["p"] = success_probability(model, grasps)

    from graspexp import compose, run      # a job as run.py runs it
    metrics = run(compose(["gripper=two", "object=cube"]), Path("outputs/runs/mine"))

    from graspexp import score_grasps      # a geometry model on a point cloud: grasps (n, 7), points (m, 3)
    p = score_grasps(load_model("outputs/runs/<run>/model.skops"), grasps, points)

    from graspexp import scene             # a scene's checked settings and components, built once
    hand = scene(["gripper=panda", "object=mug"]).gripper

The names load on first use, so `import graspexp` stays light and loading a model never loads PyBullet.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_API = {
    "load_dataset": "graspexp.dataset",
    "usable_rows": "graspexp.dataset",
    "GraspOutcome": "graspexp.dataset",
    "load_model": "graspexp.learn.models",
    "success_probability": "graspexp.learn.evaluation",
    "score_grasps": "graspexp.learn.geometry",
    "compose": "graspexp.config",
    "scene": "graspexp.config",
    "run": "graspexp.stages",
    "Settings": "graspexp.stages.settings",
}
__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    if name not in _API:
        raise AttributeError(f"module 'graspexp' has no attribute {name!r}")
    return getattr(importlib.import_module(_API[name]), name)

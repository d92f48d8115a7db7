"""The evaluate stage's scoring: a model's predictions on fresh simulated grasps, against a guess."""

from __future__ import annotations

import pandas as pd
from sklearn.pipeline import Pipeline

from graspexp.metrics import binary_metrics, majority_baseline


def score_fresh_grasps(model: Pipeline, fresh: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, float]]:
    """Predict each fresh grasp, compare with its simulated label, and report the majority-class baseline."""
    probability = model.predict_proba(fresh)[:, list(model.classes_).index(True)]
    predicted = model.predict(fresh).astype(bool)
    truth = fresh["success"].to_numpy(dtype=bool)
    metrics = binary_metrics(truth, predicted, probability)
    metrics["majority_baseline"] = majority_baseline(truth)
    metrics["success_rate"] = float(truth.mean())
    metrics["grasps"] = float(len(fresh))
    scored = fresh.assign(predicted=predicted, predicted_probability=probability)
    return scored, metrics

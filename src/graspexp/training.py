"""The train stage: balance the labels, estimate accuracy on held-out splits, fit the final model.

Every split is tuned by GridSearchCV on its own training part only, so the split's test part is data
the tuning never saw and the reported figures are honest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, StratifiedKFold, StratifiedShuffleSplit
from sklearn.pipeline import Pipeline

from graspexp.classifiers import TunableClassifier
from graspexp.metrics import binary_metrics


@dataclass(frozen=True)
class TrainSettings:
    """`splits` stratified train/test splits of `test_size`; `cv_folds` folds for the grid search."""

    splits: int = 3
    test_size: float = 0.2
    cv_folds: int = 3
    balance: bool = True
    n_jobs: int = 1


@dataclass
class TrainResult:
    model: Pipeline
    metrics: dict[str, float]
    best_params: dict[str, Any]
    test_labels: np.ndarray
    test_predictions: np.ndarray
    rows_used: int


def balance_classes(df: pd.DataFrame, seed: int) -> pd.DataFrame:
    """Down-sample the majority label to the size of the minority, reproducibly from `seed`."""
    counts = df["success"].value_counts()
    n = int(counts.min())
    parts = [group.sample(n=n, random_state=seed) for _, group in df.groupby("success")]
    return pd.concat(parts).sort_values("grasp_id", ignore_index=True)


def _search(tunable: TunableClassifier, settings: TrainSettings, seed: int) -> GridSearchCV:
    cv = StratifiedKFold(n_splits=settings.cv_folds, shuffle=True, random_state=seed)
    return GridSearchCV(clone(tunable.pipeline), tunable.grid, cv=cv, scoring="accuracy", n_jobs=settings.n_jobs)


def train_classifier(df: pd.DataFrame, tunable: TunableClassifier, settings: TrainSettings, seed: int) -> TrainResult:
    data = balance_classes(df, seed) if settings.balance else df.reset_index(drop=True)
    y = data["success"].to_numpy(dtype=bool)
    splitter = StratifiedShuffleSplit(n_splits=settings.splits, test_size=settings.test_size, random_state=seed)
    per_split: list[dict[str, float]] = []
    labels, predictions = [], []
    for train_idx, test_idx in splitter.split(data, y):
        search = _search(tunable, settings, seed).fit(data.iloc[train_idx], y[train_idx])
        test = data.iloc[test_idx]
        predicted = search.predict(test)
        per_split.append(binary_metrics(y[test_idx], predicted, search.predict_proba(test)[:, 1]))
        labels.append(y[test_idx])
        predictions.append(predicted)
    metrics: dict[str, float] = {}
    for name in per_split[0]:
        values = np.array([m[name] for m in per_split])
        metrics[f"{name}_mean"] = float(values.mean())
        metrics[f"{name}_std"] = float(values.std())
    final = _search(tunable, settings, seed).fit(data, y)
    metrics["rows"] = float(len(df))
    metrics["rows_balanced"] = float(len(data))
    metrics["cv_best_accuracy"] = float(final.best_score_)
    best = {k.removeprefix("classifier__"): v for k, v in final.best_params_.items()}
    return TrainResult(final.best_estimator_, metrics, best, np.concatenate(labels), np.concatenate(predictions), len(data))

"""Binary classification metrics, shared by the train splits and the fresh-grasp evaluation."""

from __future__ import annotations

import math

import numpy as np
from sklearn.metrics import (
    accuracy_score,
    balanced_accuracy_score,
    f1_score,
    precision_score,
    recall_score,
    roc_auc_score,
)


def binary_metrics(y_true: np.ndarray, y_pred: np.ndarray, y_score: np.ndarray) -> dict[str, float]:
    """Accuracy, balanced accuracy, precision, recall, F1 and ROC AUC (NaN when only one class is present)."""
    y_true = np.asarray(y_true, dtype=bool)
    y_pred = np.asarray(y_pred, dtype=bool)
    both_classes = len(np.unique(y_true)) == 2
    return {
        "accuracy": float(accuracy_score(y_true, y_pred)),
        "balanced_accuracy": float(balanced_accuracy_score(y_true, y_pred)) if both_classes else math.nan,
        "precision": float(precision_score(y_true, y_pred, zero_division=0)),
        "recall": float(recall_score(y_true, y_pred, zero_division=0)),
        "f1": float(f1_score(y_true, y_pred, zero_division=0)),
        "roc_auc": float(roc_auc_score(y_true, y_score)) if both_classes else math.nan,
    }


def majority_baseline(y_true: np.ndarray) -> float:
    """Accuracy of always guessing the more common label: what a model must beat to be worth anything."""
    y_true = np.asarray(y_true, dtype=bool)
    return float(max(y_true.mean(), 1.0 - y_true.mean())) if len(y_true) else math.nan

"""Metrics of predicted grasp success, shared by the held-out training folds and the fresh-grasp evaluation."""

from __future__ import annotations

import math

import numpy as np
from sklearn.metrics import (
    accuracy_score,
    average_precision_score,
    balanced_accuracy_score,
    brier_score_loss,
    f1_score,
    log_loss,
    precision_score,
    recall_score,
    roc_auc_score,
)


def binary_metrics(y_true: np.ndarray, y_pred: np.ndarray, y_score: np.ndarray) -> dict[str, float]:
    """Accuracy, balanced accuracy, precision, recall, F1 of the predicted labels; ROC AUC and average
    precision of the success probabilities (NaN when only one label is present); Brier score (their mean
    squared error, 0 is perfect)."""
    y_true = np.asarray(y_true, dtype=bool)
    y_pred = np.asarray(y_pred, dtype=bool)
    y_score = np.asarray(y_score, dtype=float)
    both_classes = len(np.unique(y_true)) == 2
    return {
        "accuracy": float(accuracy_score(y_true, y_pred)),
        "balanced_accuracy": float(balanced_accuracy_score(y_true, y_pred)) if both_classes else math.nan,
        "precision": float(precision_score(y_true, y_pred, zero_division=0)),
        "recall": float(recall_score(y_true, y_pred, zero_division=0)),
        "f1": float(f1_score(y_true, y_pred, zero_division=0)),
        "roc_auc": roc_auc(y_true, y_score),
        "average_precision": float(average_precision_score(y_true, y_score)) if both_classes else math.nan,
        "brier": float(brier_score_loss(y_true, y_score, pos_label=True)),
    }


# The tuning scores (GridSearchCV's scorer names) of success probabilities alone, as those scorers score a
# forest: the labels they judge are the forest's own, probability of success above 0.5.
PROBABILITY_SCORES = {
    "neg_log_loss": lambda y, p: -log_loss(y, p, labels=[False, True]),
    "neg_brier_score": lambda y, p: -brier_score_loss(y, p, pos_label=True),
    "roc_auc": lambda y, p: roc_auc_score(y, p),
    "average_precision": lambda y, p: average_precision_score(y, p),
    "accuracy": lambda y, p: accuracy_score(y, p > 0.5),
    "balanced_accuracy": lambda y, p: balanced_accuracy_score(y, p > 0.5),
}


def probability_score(scoring: str, y_true: np.ndarray, y_score: np.ndarray) -> float:
    """The tuning score `scoring` of success probabilities (a bagged forest's out-of-bag ones)."""
    return float(PROBABILITY_SCORES[scoring](np.asarray(y_true, dtype=bool), np.asarray(y_score, dtype=float)))


def roc_auc(y_true: np.ndarray, y_score: np.ndarray) -> float:
    """ROC AUC of the scores; NaN when only one label is present (no ranking to judge)."""
    y_true = np.asarray(y_true, dtype=bool)
    return float(roc_auc_score(y_true, y_score)) if len(np.unique(y_true)) == 2 else math.nan


def majority_baseline(y_true: np.ndarray) -> float:
    """Accuracy of always guessing the more common label: what a model must beat to be worth anything."""
    y_true = np.asarray(y_true, dtype=bool)
    return float(max(y_true.mean(), 1.0 - y_true.mean())) if len(y_true) else math.nan


def top_k_success(y_true: np.ndarray, y_score: np.ndarray, k: int) -> float:
    """Simulated success rate of the `k` candidates a planner would pick: those with the highest scores.

    Candidates tied at the cut share the remaining places at their mean success rate, so the figure does
    not depend on row order: a constant score gets exactly the base rate, a perfect one 1.0 (k <= successes).
    """
    y_true = np.asarray(y_true, dtype=float)
    y_score = np.asarray(y_score, dtype=float)
    k = min(int(k), len(y_true))
    if k < 1:
        return math.nan
    cut = np.sort(y_score)[::-1][k - 1]
    above, tied = y_score > cut, y_score == cut
    return float((y_true[above].sum() + (k - above.sum()) * y_true[tied].mean()) / k)


def planning_metrics(y_true: np.ndarray, y_score: np.ndarray, top_k: int, top_fraction: float) -> dict[str, float]:
    """Success rate of the top `top_k` and of the top `top_fraction` of the candidates ranked by score,
    and their lift: that rate over the success rate of all candidates (1 = no better than picking at random);
    the ranking's ROC AUC (NaN when only one label is present)."""
    y_true = np.asarray(y_true, dtype=bool)
    base = float(y_true.mean()) if len(y_true) else math.nan
    k = min(int(top_k), len(y_true))
    k_fraction = max(1, math.ceil(top_fraction * len(y_true)))
    found = {"top_k": float(k), "top_k_success": top_k_success(y_true, y_score, k), "top_fraction_grasps":
             float(k_fraction), "top_fraction_success": top_k_success(y_true, y_score, k_fraction),
             "ranking_roc_auc": roc_auc(y_true, y_score)}
    for name in ("top_k", "top_fraction"):
        found[f"{name}_lift"] = found[f"{name}_success"] / base if base > 0 else math.nan
    return found

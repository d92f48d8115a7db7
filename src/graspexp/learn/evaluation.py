"""Scoring a model on grasps it never saw: the held-out training folds and the fresh evaluation grasps.

Fresh grasps get the training folds' metrics, the majority-class baseline a model must beat, the
planning figures (simulated success of the grasps it ranks highest, against all of them), and the
permutation importance of each feature; the evaluate stage's figures are written by `save_evaluation`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.ensemble import ExtraTreesClassifier, RandomForestClassifier
from sklearn.pipeline import Pipeline
from threadpoolctl import threadpool_limits

from graspexp.core.files import atomic_write
from graspexp.core.settings import Spec
from graspexp.learn.metrics import binary_metrics, majority_baseline, planning_metrics, roc_auc
from graspexp.learn.models import model_pipeline
from graspexp.learn.plots import (
    save_approach_map,
    save_calibration,
    save_confusion_matrix,
    save_importance,
    save_roc_curve,
)

# The models see a few hundred rows: OpenMP and BLAS threads cost more than they save (boosting ran 30 times
# slower on a busy 2-core machine) and parallel sweep jobs would oversubscribe the cores. train.n_jobs
# (processes) is the parallelism knob instead.
single_threaded = threadpool_limits.wrap(limits=1)
# Shuffled copies of the features scored in one prediction, at most this many numbers (256 MB): every copy at once
# for a single object's few hundred grasps, a block of features at a time for a novel-object study's thousands.
IMPORTANCE_CELLS = 32_000_000


@dataclass(frozen=True)
class EvaluateSettings:
    """Planning: the `top_k` candidates and the top `top_fraction` of them, ranked by predicted success.
    `importance_repeats`: shuffles of each feature for its permutation importance."""

    top_k: Annotated[int, Spec("planning: the simulated success rate of the k grasps ranked most likely to "
                               "succeed", ge=1)] = 10
    top_fraction: Annotated[float, Spec("... and of this share of them", gt=0, le=1)] = 0.1
    importance_repeats: Annotated[int, Spec("shuffles per feature for the permutation importance", ge=1)] = 10


@dataclass
class Evaluation:
    """Every fresh grasp with `label`, `predicted` and `predicted_probability` (of its recorded pose) and
    `expected_probability` (of its expected pose, which planning ranks by); the metrics; and the
    permutation importance table (one row per feature the classifier sees)."""

    scored: pd.DataFrame
    metrics: dict[str, float]
    importance: pd.DataFrame


FORESTS = (RandomForestClassifier, ExtraTreesClassifier)  # whose predict is the argmax of their predict_proba


def success_probability(model: Any, rows: pd.DataFrame) -> np.ndarray:
    """The predicted probability that each grasp succeeds (a fitted pipeline or search over dataset rows)."""
    return _of_success(model, model.predict_proba(rows))


def _of_success(model: Any, probability: np.ndarray) -> np.ndarray:
    """The success column of the model's `predict_proba`."""
    return probability[:, list(model.classes_).index(True)]


def score_rows(model: Any, rows: pd.DataFrame, label: Any) -> pd.DataFrame:
    """`rows` with their true `label`, the `predicted` label and the `predicted_probability` of success.

    A pipeline ending in a forest predicts the class of highest probability (scikit-learn's forests' `predict` is
    exactly that), so its trees are walked once here, not once for each; any other model is asked for both."""
    probability = model.predict_proba(rows)
    if isinstance(model, Pipeline) and isinstance(model[-1], FORESTS):
        predicted = np.asarray(model.classes_).take(np.argmax(probability, axis=1))
    else:
        predicted = model.predict(rows)
    return rows.assign(label=np.asarray(label, dtype=bool), predicted=np.asarray(predicted, dtype=bool),
                       predicted_probability=_of_success(model, probability))


def scored_metrics(scored: pd.DataFrame) -> dict[str, float]:
    return binary_metrics(scored["label"], scored["predicted"], scored["predicted_probability"])


def feature_importance(model: Any, rows: pd.DataFrame, label: Any, repeats: int, seed: int) -> pd.DataFrame:
    """Drop in ROC AUC when one feature the classifier sees is shuffled, mean and std over `repeats`
    seeded shuffles (the same `repeats` orders for every feature); NaN when `rows` hold one label only (no
    ranking to spoil). The features are the feature set's outputs, not the raw columns, so a derived feature
    is judged as the classifier uses it. Every shuffled copy is scored in one prediction: a forest pays its
    per-tree cost once, not once per feature and shuffle (scikit-learn's permutation_importance), up to
    IMPORTANCE_CELLS numbers at a time."""
    pipeline = model_pipeline(model)  # the cut a tuned threshold adds does not move the ROC AUC
    features, classifier = pipeline[0], pipeline[1:]
    names = [str(name) for name in features.get_feature_names_out()]
    label = np.asarray(label, dtype=bool)
    if len(np.unique(label)) < 2:
        return pd.DataFrame({"feature": names, "importance_mean": np.nan, "importance_std": np.nan})
    inputs = features.transform(rows)
    table = np.asarray(inputs, dtype=float)
    n, width = table.shape
    rng = np.random.default_rng(seed)
    orders = [rng.permutation(n) for _ in range(repeats)]
    block = max(1, IMPORTANCE_CELLS // (repeats * n * width))  # features whose shuffled copies are scored at once
    probabilities = np.empty((width, repeats, n))
    for first in range(0, width, block):
        features_here = range(first, min(first + block, width))
        shuffled = np.repeat(table[None], len(features_here) * repeats, axis=0)  # copy k * repeats + r: k-th, order r
        for k, j in enumerate(features_here):
            for r, order in enumerate(orders):
                shuffled[k * repeats + r, :, j] = table[order, j]
        stacked = shuffled.reshape(-1, width)
        if isinstance(inputs, pd.DataFrame):  # a classifier fitted on named columns is given named columns
            stacked = pd.DataFrame(stacked, columns=inputs.columns)
        probabilities[features_here.start:features_here.stop] = success_probability(classifier, stacked).reshape(
            len(features_here), repeats, n)
    drops = roc_auc(label, success_probability(classifier, inputs)) - np.array(
        [[roc_auc(label, p) for p in per_feature] for per_feature in probabilities])
    found = pd.DataFrame({"feature": names, "importance_mean": drops.mean(axis=1), "importance_std": drops.std(axis=1)})
    return found.sort_values("importance_mean", ascending=False, ignore_index=True)


@single_threaded
def evaluate_model(model: Any, fresh: pd.DataFrame, truth: pd.Series, expected: pd.DataFrame,
                   settings: EvaluateSettings, seed: int) -> Evaluation:
    """Predict each fresh grasp and compare with its simulated `truth`.

    The classification figures judge the poses the trials recorded, as training does. Planning ranks the
    grasps by `expected`, their expected pose columns row for row (`expected_probability`), as a planner
    must rank candidates before executing any."""
    scored = score_rows(model, fresh, truth).assign(expected_probability=success_probability(model, expected))
    label, ranking = scored["label"].to_numpy(), scored["expected_probability"].to_numpy()
    metrics = scored_metrics(scored)
    metrics["majority_baseline"] = majority_baseline(label)
    metrics["success_rate"] = float(label.mean())
    metrics["grasps"] = float(len(fresh))
    metrics.update(planning_metrics(label, ranking, settings.top_k, settings.top_fraction))
    return Evaluation(scored, metrics, feature_importance(model, fresh, label, settings.importance_repeats, seed))


def per_object(scored: pd.DataFrame, top_k: int) -> tuple[dict[str, float], pd.DataFrame]:
    """Planning on each object of a set, as a planner meets a new object: the grasp the model ranks first among
    the object's candidates (top-1, by `expected_probability`, ties by grasp id), its top `top_k`, and what a
    random pick (the sampler's base rate) and an oracle (at least one candidate succeeds) would do. The figures
    are means over objects; the table has one row per object."""
    rows = []
    for name, grasps in scored.sort_values(["expected_probability", "grasp_id"], ascending=[False, True]) \
            .groupby("object", sort=True):
        label = grasps["label"].to_numpy(dtype=bool)
        rows.append({"object": name, "grasps": len(grasps), "base_rate": float(label.mean()),
                     "top_1_success": float(label[0]), f"top_{top_k}_success": float(label[:top_k].mean()),
                     "oracle": float(label.any()),
                     "roc_auc": roc_auc(grasps["label"], grasps["predicted_probability"])})
    table = pd.DataFrame(rows)
    graspable = table[table["oracle"] == 1.0]
    metrics = {"objects": float(len(table)), "top_1_success": float(table["top_1_success"].mean()),
               f"top_{top_k}_success_per_object": float(table[f"top_{top_k}_success"].mean()),
               "base_rate": float(table["base_rate"].mean()), "oracle": float(table["oracle"].mean()),
               "top_1_success_of_oracle": float(graspable["top_1_success"].mean()) if len(graspable) else np.nan}
    return metrics, table


def learning_curve(models: Mapping[str, Any], rows: pd.DataFrame, label: pd.Series, fresh: pd.DataFrame,
                   expected: pd.DataFrame, truth: pd.Series, sizes: Sequence[int], top_k: int, seed: int,
                   training: Callable[[pd.DataFrame], tuple[pd.DataFrame, np.ndarray]]) -> pd.DataFrame:
    """How many objects a model needs: each of `models` (fitted pipelines, their tuned parameters kept) fitted
    again on the training `rows` of the first n objects of a seeded order, for each n of `sizes` up to the
    objects there are, as the train stage fits its final model (`training(rows)`: the rows it fits to and their
    labels, balanced if it balances), and scored on the `fresh` grasps of the held-out objects as evaluation scores
    them: at all the objects, the run's own model and figures."""
    order = np.random.default_rng(seed).permutation(np.array(sorted(rows["object"].astype(str).unique())))
    label = np.asarray(label, dtype=bool)
    found = []
    for count in sorted({min(int(size), len(order)) for size in sizes}):
        chosen = rows["object"].astype(str).isin(order[:count]).to_numpy()
        if len(np.unique(label[chosen])) < 2:
            continue  # one label only: nothing to learn from
        fitted_rows, fitted_label = training(rows[chosen])
        for name, model in models.items():
            fitted = clone(model_pipeline(model)).fit(fitted_rows, fitted_label)
            probability = success_probability(fitted, fresh)
            scored = fresh[["object", "grasp_id"]].assign(label=np.asarray(truth, dtype=bool),
                                                           predicted_probability=probability,
                                                           expected_probability=success_probability(fitted, expected))
            planning, _ = per_object(scored, top_k)
            found.append({"model": name, **planning, "training_objects": count, "grasps": len(fitted_rows),
                          "roc_auc": roc_auc(scored["label"], probability)})
    return pd.DataFrame(found)


def save_evaluation(evaluation: Evaluation, rest_rpy: tuple[float, ...] | None, title: str,
                    folder: Path) -> list[Path]:
    """The evaluate stage's files: the importance table and the figures (ROC curve and calibration only
    when both labels occur; the approach map for the object resting in `rest_rpy`, none for a set of objects)."""
    scored, importance = evaluation.scored, evaluation.importance
    paths = [atomic_write(folder / "feature_importance.csv", lambda tmp: importance.to_csv(tmp, index=False)),
             save_confusion_matrix(scored["label"], scored["predicted"], title, folder / "confusion_matrix_eval.png"),
             save_importance(importance, title, folder / "feature_importance_eval.png")]
    if rest_rpy is not None:
        paths.append(save_approach_map(scored, rest_rpy, title, folder / "approach_map_eval.png"))
    if scored["label"].nunique() == 2:
        paths += [save_roc_curve(scored, title, folder / "roc_curve_eval.png"),
                  save_calibration(scored, title, folder / "calibration_eval.png")]
    return paths

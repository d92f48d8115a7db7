"""The train stage: estimate how well a classifier predicts held-out grasps, then fit the final model.

Nested cross-validation: every outer training part is tuned by GridSearchCV on its own inner folds, so
the held-out part it is scored on is data the tuning never saw. Held-out parts keep the dataset's own
label mix (balancing, when asked for, down-samples training parts only), so their figures are what
fresh grasps will show. One estimate per pass: with `scheme=repeated_kfold` a pass is one repeat of
stratified k-fold, its held-out predictions pooled over all rows (each row held out once, as Forman and
Scholz recommend for F1 and ROC AUC on small data); with `scheme=splits` (the report's) one stratified
train/test split. Reported: mean and std over the passes.

A classifier calls a grasp a success when its probability is above 0.5. When most grasps succeed, that
cut labels nearly everything a success and the balanced accuracy suffers although the ranking is good;
`decision_threshold=tuned` moves the cut to where the balanced accuracy of the inner folds is highest
(found on the training part only, as the tuning is), and leaves the probabilities as they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Annotated, Any, Literal

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.model_selection import (
    FixedThresholdClassifier,
    GridSearchCV,
    RepeatedStratifiedKFold,
    StratifiedKFold,
    StratifiedShuffleSplit,
    TunedThresholdClassifierCV,
)
from sklearn.pipeline import Pipeline

from graspexp.core.errors import ConfigError
from graspexp.core.settings import PROCESSES, Spec, cores, process_count
from graspexp.dataset import check_finite, usable_rows
from graspexp.learn.classifiers import TunableClassifier
from graspexp.learn.evaluation import score_rows, scored_metrics, single_threaded

SCHEMES = ("repeated_kfold", "splits")
# GridSearchCV scorers that judge the success probability, which planning ranks by, or the label.
SCORINGS = ("neg_log_loss", "neg_brier_score", "roc_auc", "average_precision", "accuracy", "balanced_accuracy")
TARGETS = ("success", "robust")
DECISION_THRESHOLDS = ("default", "tuned")  # the classifier's own 0.5, or the cut that maximises balanced accuracy


@dataclass(frozen=True)
class TrainSettings:
    """`scheme`: `repeated_kfold` (`outer_folds` stratified folds, `repeats` times) or `splits`
    (`splits` stratified train/test splits of `test_size`, the report's). `cv_folds` inner folds tune
    each training part by `scoring`. `balance`: down-sample the majority label of training parts.
    `target`: `success` (the trial's label) or `robust` (robustness score >= `robust_threshold`).
    `decision_threshold`: `default` (the classifier's own labels: probability above 0.5, or for svm the
    sign of its decision function) or `tuned` (the cut that maximises the inner folds' balanced accuracy)."""

    scheme: Annotated[str, Spec("held-out estimate: repeated stratified k-fold, or the report's splits",
                                choices=SCHEMES)] = "repeated_kfold"
    outer_folds: Annotated[int, Spec("repeated_kfold: stratified folds per repeat", ge=2)] = 5
    repeats: Annotated[int, Spec("repeated_kfold: repeats, each a new shuffle", ge=1)] = 3
    splits: Annotated[int, Spec("splits: stratified train/test splits", ge=1)] = 3
    test_size: Annotated[float, Spec("splits: the held-out share of each", gt=0, lt=1)] = 0.2
    cv_folds: Annotated[int, Spec("GridSearchCV folds tuning each training part and the final model", ge=2)] = 3
    scoring: Annotated[str, Spec("the tuning score", choices=SCORINGS)] = "neg_log_loss"
    balance: Annotated[bool, Spec("down-sample the majority label of each training part (seeded)")] = True
    n_jobs: Annotated[int | Literal["auto"], Spec("processes for the grid search, or auto (one per core); the "
                                                  "model is the same for any count", ge=1, le=cores,
                                                  allowed=PROCESSES)] = "auto"
    target: Annotated[str, Spec("what a model learns: the trial's label, or robustness >= robust_threshold",
                                choices=TARGETS)] = "success"
    robust_threshold: Annotated[float, Spec("target=robust: the robustness a grasp needs", ge=0, le=1)] = 0.8
    decision_threshold: Annotated[str, Spec("the classifier's own cut, or the one with the best inner-fold "
                                            "balanced accuracy", choices=DECISION_THRESHOLDS)] = "default"

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_jobs", process_count(self.n_jobs))  # `auto` read once, here


@dataclass
class TrainResult:
    """The final model (the pipeline, or with `decision_threshold=tuned` a FixedThresholdClassifier
    wrapping it at the tuned cut), the held-out figures, the tuned parameters, and every held-out
    prediction (the rows with `label`, `predicted` and `predicted_probability`; a row once per pass)."""

    model: Pipeline | FixedThresholdClassifier
    metrics: dict[str, float]
    best_params: dict[str, Any]
    held_out: pd.DataFrame


def labels_for(df: pd.DataFrame, settings: TrainSettings) -> pd.Series:
    """The label a model learns: the trial's success, or a robustness score above the threshold."""
    if settings.target == "success":
        return df["success"].astype(bool)
    if "robustness" not in df.columns or df["robustness"].isna().all():
        raise ConfigError("train.target", "robust", "a dataset with robustness scores",
                          "collect it with collect.perturbations=K (K > 0)")
    return df["robustness"] >= settings.robust_threshold


def min_per_label(settings: TrainSettings) -> int:
    """Fewest grasps of each label for which every training part still gives each inner fold both labels."""
    held_out = settings.test_size if settings.scheme == "splits" else 1.0 / settings.outer_folds
    return math.ceil(settings.cv_folds / (1.0 - held_out)) + 1


def rarest_label_count(df: pd.DataFrame, settings: TrainSettings) -> int:
    """Usable rows of the rarer label (0 when only one label occurs): what decides whether a model can be trained."""
    counts = labels_for(usable_rows(df), settings).value_counts()
    return int(counts.min()) if len(counts) == 2 else 0


def check_trainable(dataset: pd.DataFrame, settings: TrainSettings, source: str) -> None:
    """Finite features, both labels, and enough of the rarer one for every split and fold to see it."""
    check_finite(dataset, "train.dataset", source)
    needed = min_per_label(settings)
    if rarest_label_count(dataset, settings) < needed:
        counts = labels_for(usable_rows(dataset), settings).value_counts()
        found = ", ".join(f"{int(n)} {'positives' if label else 'negatives'}" for label, n in counts.items())
        raise ConfigError("train.dataset", f"{source} ({found or 'no usable rows'})",
                          f"at least {needed} grasps of each label for train.cv_folds={settings.cv_folds}",
                          "collect more grasps (collect.num_grasps) or change the sampler so both outcomes occur")


def balance_classes(df: pd.DataFrame, y: pd.Series, seed: int) -> pd.DataFrame:
    """Down-sample the majority label to the size of the minority, reproducibly from `seed`."""
    n = int(y.value_counts().min())
    parts = [df[y == label].sample(n=n, random_state=seed) for label in (False, True)]
    return pd.concat(parts).sort_values("grasp_id", ignore_index=True)


def _passes(settings: TrainSettings, seed: int) -> tuple[Any, int]:
    """The outer splitter and how many of its consecutive splits make one pass."""
    if settings.scheme == "splits":
        return StratifiedShuffleSplit(n_splits=settings.splits, test_size=settings.test_size, random_state=seed), 1
    folds = RepeatedStratifiedKFold(n_splits=settings.outer_folds, n_repeats=settings.repeats, random_state=seed)
    return folds, settings.outer_folds


@dataclass
class _Fitted:
    """A training part's tuned model: `model` predicts (the search's best, or it behind its tuned cut)."""

    search: GridSearchCV
    model: Pipeline | FixedThresholdClassifier


def _training_rows(data: pd.DataFrame, settings: TrainSettings, seed: int) -> tuple[pd.DataFrame, np.ndarray]:
    """The rows a model is fitted to (balanced first if asked) and their labels."""
    if settings.balance:
        data = balance_classes(data, labels_for(data, settings), seed)
    return data, labels_for(data, settings).to_numpy(dtype=bool)


def _fit(tunable: TunableClassifier, data: pd.DataFrame, settings: TrainSettings, seed: int) -> _Fitted:
    """Tune on `data` alone (balanced first if asked) and refit the best candidate on all of it; with
    `decision_threshold=tuned`, then find its cut on the same inner folds."""
    data, y = _training_rows(data, settings, seed)
    cv = StratifiedKFold(n_splits=settings.cv_folds, shuffle=True, random_state=seed)
    search = GridSearchCV(clone(tunable.pipeline), tunable.grid, cv=cv, scoring=settings.scoring,
                          n_jobs=settings.n_jobs, error_score="raise").fit(data, y)
    if settings.decision_threshold == "default":
        return _Fitted(search, search.best_estimator_)
    cut = TunedThresholdClassifierCV(clone(search.best_estimator_), scoring="balanced_accuracy", cv=cv,
                                     n_jobs=settings.n_jobs).fit(data, y).best_threshold_
    # A plain wrapper around the refitted best: it saves with skops' default trusted types.
    return _Fitted(search, FixedThresholdClassifier(clone(search.best_estimator_), threshold=float(cut)).fit(data, y))


@single_threaded
def train_classifier(df: pd.DataFrame, tunable: TunableClassifier, settings: TrainSettings, seed: int) -> TrainResult:
    """The held-out estimate over the passes, then the final model tuned and fitted on all usable rows."""
    data = usable_rows(df)
    y = labels_for(data, settings).to_numpy(dtype=bool)
    splitter, per_pass = _passes(settings, seed)
    held_out: list[pd.DataFrame] = []
    for number, (train_idx, test_idx) in enumerate(splitter.split(data, y)):
        part = _fit(tunable, data.iloc[train_idx], settings, seed)
        scored = score_rows(part.model, data.iloc[test_idx], y[test_idx])
        held_out.append(scored.assign(held_out_pass=number // per_pass))
    predictions = pd.concat(held_out, ignore_index=True)
    per_pass_metrics = [scored_metrics(rows) for _, rows in predictions.groupby("held_out_pass")]
    metrics: dict[str, float] = {}
    for name in per_pass_metrics[0]:
        values = np.array([m[name] for m in per_pass_metrics])
        metrics[f"{name}_mean"] = float(values.mean())
        metrics[f"{name}_std"] = float(values.std())
    final = _fit(tunable, data, settings, seed)
    fitted = 2 * int(pd.Series(y).value_counts().min()) if settings.balance else len(data)
    metrics.update(rows=float(len(data)), rows_fitted=float(fitted), passes=float(len(per_pass_metrics)),
                   cv_best_score=float(final.search.best_score_))
    if isinstance(final.model, FixedThresholdClassifier):
        metrics["decision_threshold"] = float(final.model.threshold)
    best = {k.removeprefix("classifier__"): v for k, v in final.search.best_params_.items()}
    return TrainResult(final.model, metrics, best, predictions)


class ChoosingModel:
    """The classifier active sampling chooses each round's grasps with: tuned by its grid once, on the first
    rows that can train it (the initial random grasps), as the train stage would tune it; then refitted with
    those parameters every round (a search per round costs minutes for boosting, more than the round's
    simulation). Called with the grasps so far; None while a label has too few usable rows to train on."""

    def __init__(self, tunable: TunableClassifier, settings: TrainSettings, seed: int) -> None:
        self.tunable, self.settings, self.seed = tunable, settings, seed
        self.params: dict[str, Any] | None = None

    @single_threaded
    def __call__(self, df: pd.DataFrame) -> Pipeline | None:
        if rarest_label_count(df, self.settings) < min_per_label(self.settings):
            return None
        data = usable_rows(df)
        if self.params is None:  # the search's refit is the first round's model
            search = _fit(self.tunable, data, replace(self.settings, decision_threshold="default"), self.seed).search
            self.params = search.best_params_
            return search.best_estimator_
        model = clone(self.tunable.pipeline).set_params(**self.params)
        return model.fit(*_training_rows(data, self.settings, self.seed))

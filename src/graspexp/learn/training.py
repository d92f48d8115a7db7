"""The train stage: estimate how well a classifier predicts held-out grasps, then fit the final model.

Nested cross-validation: every outer training part is tuned on its own rows alone, so the held-out part it
is scored on is data the tuning never saw. Held-out parts keep the dataset's own label mix (balancing, when
asked for, down-samples training parts only), so their figures are what fresh grasps will show. One estimate
per pass: with `scheme=repeated_kfold` a pass is one repeat of stratified k-fold, its held-out predictions
pooled over all rows (each row held out once, as Forman and Scholz recommend for F1 and ROC AUC on small
data); with `scheme=splits` (the report's) one stratified train/test split. Reported: mean and std over the
passes.

Tuning a training part scores every candidate of the grid on it, by one of two inner estimates:
`cv_folds` stratified inner folds, the best candidate then refitted to the whole part (GridSearchCV's
search, fit for fit); or, for a bagged forest, its out-of-bag predictions (each row predicted by the trees
whose bootstrap left it out): one fit per candidate to the whole part, and the best one's fit is the part's
model. The final model is the candidate with the best mean inner score over all the outer training parts
(which between them cover every row), fitted once to all usable rows: a search of its own would redo what
they did. Every fit of a step (all parts, candidates and inner folds) is one task in one pool of `n_jobs`
processes; each is seeded alone, so a given seed gives the same model for any count.

A classifier calls a grasp a success when its probability is above 0.5. When most grasps succeed, that
cut labels nearly everything a success and the balanced accuracy suffers although the ranking is good;
`decision_threshold=tuned` moves the cut to where the balanced accuracy of the inner folds is highest
(found on the training part only, as the tuning is), and leaves the probabilities as they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from sklearn.base import clone
from sklearn.metrics import get_scorer
from sklearn.model_selection import (
    FixedThresholdClassifier,
    GroupShuffleSplit,
    ParameterGrid,
    RepeatedStratifiedKFold,
    StratifiedGroupKFold,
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
from graspexp.learn.metrics import PROBABILITY_SCORES, probability_score

SCHEMES = ("repeated_kfold", "splits")
# GridSearchCV scorers that judge the success probability, which planning ranks by, or the label.
SCORINGS = tuple(PROBABILITY_SCORES)
TARGETS = ("success", "robust")
DECISION_THRESHOLDS = ("default", "tuned")  # the classifier's own 0.5, or the cut that maximises balanced accuracy
TUNINGS = ("auto", "cv", "oob")  # the inner estimate: oob where the classifier bags, inner folds, out-of-bag


@dataclass(frozen=True)
class TrainSettings:
    """`scheme`: `repeated_kfold` (`outer_folds` stratified folds, `repeats` times) or `splits`
    (`splits` stratified train/test splits of `test_size`, the report's). `tuning` scores each training
    part's candidates by `scoring`: on `cv_folds` inner folds (`cv`), by a bagged forest's out-of-bag
    predictions (`oob`), or `auto` (oob for a forest that bootstraps, cv otherwise).
    `balance`: down-sample the majority label of training parts.
    `target`: `success` (the trial's label) or `robust` (robustness score >= `robust_threshold`).
    `decision_threshold`: `default` (the classifier's own labels: probability above 0.5, or for svm the
    sign of its decision function) or `tuned` (the cut that maximises the inner folds' balanced accuracy)."""

    scheme: Annotated[str, Spec("held-out estimate: repeated stratified k-fold, or the report's splits",
                                choices=SCHEMES)] = "repeated_kfold"
    outer_folds: Annotated[int, Spec("repeated_kfold: stratified folds per repeat", ge=2)] = 5
    repeats: Annotated[int, Spec("repeated_kfold: repeats, each a new shuffle", ge=1)] = 3
    splits: Annotated[int, Spec("splits: stratified train/test splits", ge=1)] = 3
    test_size: Annotated[float, Spec("splits: the held-out share of each", gt=0, lt=1)] = 0.2
    tuning: Annotated[str, Spec("how each training part's candidates are scored: cv (cv_folds inner folds, split "
                                "by object for an object set), oob "
                                "(a bagged forest's out-of-bag predictions, one fit per candidate), auto (oob for a "
                                "forest that bootstraps, cv otherwise)", choices=TUNINGS)] = "auto"
    cv_folds: Annotated[int, Spec("inner folds tuning each training part (tuning=cv) and a tuned decision "
                                  "threshold", ge=2)] = 3
    scoring: Annotated[str, Spec("the tuning score", choices=SCORINGS)] = "neg_log_loss"
    balance: Annotated[bool, Spec("down-sample the majority label of each training part (seeded)")] = True
    n_jobs: Annotated[int | Literal["auto"], Spec("processes for the tuning fits, or auto (one per core, or the "
                                                  "job's share of them when sweep jobs run side by side; those the "
                                                  "workers leave while the evaluation's fresh grasps are simulated "
                                                  "beside the training); the model is the same for any count",
                                                  ge=1, le=cores, allowed=PROCESSES)] = "auto"
    target: Annotated[str, Spec("what a model learns: the trial's label, or robustness >= robust_threshold",
                                choices=TARGETS)] = "success"
    robust_threshold: Annotated[float, Spec("target=robust: the robustness a grasp needs", ge=0, le=1)] = 0.8
    decision_threshold: Annotated[str, Spec("the classifier's own cut, or the one with the best inner-fold "
                                            "balanced accuracy", choices=DECISION_THRESHOLDS)] = "default"

    @property
    def processes(self) -> int:
        """n_jobs as a count: `auto` is one per core, or the job's share of them."""
        return process_count(self.n_jobs)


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
                          "collect more grasps (collect.num_grasps), or take a sampler whose grasps fail more often "
                          "(sampler=hemisphere_wide does) so both outcomes occur")


def check_planned(objects: int, rows: int, settings: TrainSettings, inner_folds: bool) -> None:
    """What can be known of a training before its grasps are collected, from how many `objects` and `rows` it will
    have: folds split by object need that many objects in every part, and each label needs `min_per_label` rows."""
    if objects > 1 and settings.scheme == "repeated_kfold" and settings.outer_folds > objects:
        raise ConfigError("train.outer_folds", settings.outer_folds, f"at most the {objects} objects of the dataset "
                          "(its folds are split by object)", "lower it, or collect on more objects")
    if objects > 1 and inner_folds:
        held_out = math.ceil(objects * settings.test_size) if settings.scheme == "splits" else \
            math.ceil(objects / settings.outer_folds)
        if settings.cv_folds > objects - held_out:
            raise ConfigError("train.cv_folds", settings.cv_folds, f"at most the {objects - held_out} objects of a "
                              f"training part of {objects} objects (its inner folds are split by object)",
                              "lower it, or collect on more objects")
    if rows < 2 * min_per_label(settings):
        raise ConfigError("collect.num_grasps", rows if objects == 1 else f"{rows // objects} x {objects} objects",
                          f"at least {2 * min_per_label(settings)} grasps in all: {min_per_label(settings)} of each "
                          f"label for train.cv_folds={settings.cv_folds}, whatever the outcomes",
                          "collect more grasps, or lower train.cv_folds")


def out_of_bag(tunable: TunableClassifier, settings: TrainSettings) -> bool:
    """Whether training parts are tuned by out-of-bag predictions: `tuning=oob`, or `auto` with a classifier
    that bags (one with `oob_score` that bootstraps in every candidate); `oob` without one is a ConfigError."""
    params = tunable.pipeline[-1].get_params()
    bags = "oob_score" in params and all(candidate.get("classifier__bootstrap", params.get("bootstrap"))
                                         for candidate in ParameterGrid(tunable.grid))
    if settings.tuning == "oob" and not bags:
        raise ConfigError("train.tuning", "oob", "a classifier that bags: random_forest with bootstrap true in its "
                          "params and every grid candidate", "train.tuning=cv, or auto (oob where it can)")
    return bags and settings.tuning != "cv"


def balance_classes(df: pd.DataFrame, y: pd.Series, seed: int) -> pd.DataFrame:
    """Down-sample the majority label to the size of the minority, reproducibly from `seed`."""
    n = int(y.value_counts().min())
    parts = [df[y == label].sample(n=n, random_state=seed) for label in (False, True)]
    return pd.concat(parts).sort_values("grasp_id", ignore_index=True)


def outer_splits(data: pd.DataFrame, y: np.ndarray, settings: TrainSettings,
            seed: int) -> tuple[list[tuple[np.ndarray, np.ndarray]], int]:
    """The outer (training part, held-out part) index pairs and how many consecutive ones make one pass. Rows of
    several objects (an object set's) are split by object, so no object is in both parts of a pair: the estimate
    is then of grasps on objects the model has not seen."""
    objects = _objects(data)
    if objects is None:
        if settings.scheme == "splits":
            splitter: Any = StratifiedShuffleSplit(n_splits=settings.splits, test_size=settings.test_size,
                                                   random_state=seed)
        else:
            splitter = RepeatedStratifiedKFold(n_splits=settings.outer_folds, n_repeats=settings.repeats,
                                               random_state=seed)
        return list(splitter.split(data, y)), 1 if settings.scheme == "splits" else settings.outer_folds
    if settings.scheme == "splits":
        grouped = GroupShuffleSplit(n_splits=settings.splits, test_size=settings.test_size, random_state=seed)
        return list(grouped.split(data, y, objects)), 1
    count = len(set(objects))
    if count < settings.outer_folds:
        raise ConfigError("train.outer_folds", settings.outer_folds, f"at most the {count} objects of the dataset "
                          "(its folds are split by object)")
    pairs = []
    for repeat in range(settings.repeats):  # each repeat a new shuffle of the objects into folds
        state = int(np.random.default_rng([seed, repeat]).integers(2**31))
        folds = StratifiedGroupKFold(n_splits=settings.outer_folds, shuffle=True, random_state=state)
        pairs += list(folds.split(data, y, objects))
    return pairs, settings.outer_folds


def _inner_folds(rows: pd.DataFrame, y: np.ndarray, settings: TrainSettings,
                 seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """A training part's inner folds, split by object for rows of several objects (like the outer ones), so
    tuning too is scored on objects the candidate was not fitted to."""
    objects = _objects(rows)
    if objects is None:
        return list(StratifiedKFold(n_splits=settings.cv_folds, shuffle=True, random_state=seed).split(rows, y))
    if len(set(objects)) < settings.cv_folds:
        raise ConfigError("train.cv_folds", settings.cv_folds, f"at most the {len(set(objects))} objects of a "
                          "training part (its inner folds are split by object)")
    return list(StratifiedGroupKFold(n_splits=settings.cv_folds, shuffle=True, random_state=seed).split(rows, y,
                                                                                                        objects))


def _objects(data: pd.DataFrame) -> np.ndarray | None:
    """Each row's object, for rows of several objects (an object set's); None for one object's."""
    return data["object"].to_numpy() if "object" in data and data["object"].nunique() > 1 else None


def training_rows(data: pd.DataFrame, settings: TrainSettings, seed: int) -> tuple[pd.DataFrame, np.ndarray]:
    """The rows a model is fitted to (balanced first if asked) and their labels."""
    if settings.balance:
        data = balance_classes(data, labels_for(data, settings), seed)
    return data, labels_for(data, settings).to_numpy(dtype=bool)


@dataclass(frozen=True)
class _Part:
    """A training part: the rows its models are fitted to (balanced if asked) and their labels, and the
    held-out rows it is scored on with their labels (none for the final model's part, all usable rows)."""

    rows: pd.DataFrame
    y: np.ndarray
    test: pd.DataFrame | None = None
    test_y: np.ndarray | None = None

    def scored(self, model: Any) -> pd.DataFrame | None:
        return None if self.test is None else score_rows(model, self.test, self.test_y)


def _part(data: pd.DataFrame, settings: TrainSettings, seed: int, test: pd.DataFrame | None = None,
          test_y: np.ndarray | None = None) -> _Part:
    return _Part(*training_rows(data, settings, seed), test, test_y)


# -- the tasks of the pool: each fits one model, seeded by its parameters alone --------------------------
def _fold_score(model: Pipeline, part: _Part, train: np.ndarray, test: np.ndarray, scoring: str) -> float:
    """A candidate's score on one inner fold of a training part, as GridSearchCV scores it."""
    model.fit(part.rows.iloc[train], part.y[train])
    return float(get_scorer(scoring)(model, part.rows.iloc[test], part.y[test]))


def _out_of_bag_score(model: Pipeline, part: _Part, scoring: str) -> tuple[float, pd.DataFrame | None]:
    """A bagged candidate fitted to a whole training part: its out-of-bag score, and its held-out predictions
    (the part's, should it win)."""
    model.set_params(classifier__oob_score=True).fit(part.rows, part.y)
    forest = model[-1]
    probability = forest.oob_decision_function_[:, list(forest.classes_).index(True)]
    voted = np.isfinite(probability)  # with few trees a row can be in every bootstrap: no tree to vote on it
    return probability_score(scoring, part.y[voted], probability[voted]), part.scored(model)


def _refit(model: Pipeline, part: _Part, settings: TrainSettings, seed: int) -> tuple[Any, pd.DataFrame | None]:
    """A part's chosen candidate fitted to all of it (with `decision_threshold=tuned` behind the cut its inner
    folds find best): the fitted model for the final part (a held-out part's stays in the worker), and the
    held-out predictions."""
    if settings.decision_threshold == "tuned":
        cut = TunedThresholdClassifierCV(clone(model), scoring="balanced_accuracy",
                                         cv=_inner_folds(part.rows, part.y, settings, seed)).fit(
            part.rows, part.y).best_threshold_
        # A plain wrapper around the refitted candidate: it saves with skops' default trusted types.
        model = FixedThresholdClassifier(model, threshold=float(cut))
    model.fit(part.rows, part.y)
    return (model if part.test is None else None), part.scored(model)


# -- tuning --------------------------------------------------------------------------------------------
def _candidates(tunable: TunableClassifier) -> list[dict[str, Any]]:
    """The grid's candidates in GridSearchCV's order (which breaks ties: the first best wins)."""
    return list(ParameterGrid(tunable.grid))


def _best(scores: np.ndarray) -> int:
    """The first candidate with the highest score (a NaN score counts as the worst)."""
    return int(np.argmax(np.nan_to_num(scores, nan=-np.inf)))


def _inner_scores(parallel: Parallel, tunable: TunableClassifier, parts: list[_Part], settings: TrainSettings,
                  seed: int) -> tuple[np.ndarray, list[list[pd.DataFrame | None]] | None]:
    """Every candidate's inner score on every training part (parts x candidates); out of bag, also each
    candidate's held-out predictions (parts x candidates), which the inner folds leave to the refit."""
    candidates = _candidates(tunable)
    model = [clone(tunable.pipeline).set_params(**candidate) for candidate in candidates]
    if out_of_bag(tunable, settings):
        found = parallel(delayed(_out_of_bag_score)(clone(m), part, settings.scoring) for part in parts for m in model)
        scores = np.array([score for score, _ in found]).reshape(len(parts), len(candidates))
        scored = [[rows for _, rows in found[i:i + len(candidates)]] for i in range(0, len(found), len(candidates))]
        return scores, scored
    splits = [_inner_folds(part.rows, part.y, settings, seed) for part in parts]
    found = parallel(delayed(_fold_score)(clone(m), part, train, test, settings.scoring)
                     for part, split in zip(parts, splits) for m in model for train, test in split)
    # GridSearchCV's mean_test_score: the plain mean over the folds.
    return np.array(found).reshape(len(parts), len(candidates), settings.cv_folds).mean(axis=2), None


def tuned_params(tunable: TunableClassifier, data: pd.DataFrame, settings: TrainSettings,
                 seed: int) -> dict[str, Any]:
    """The candidate that tuning `data` (usable rows; balanced first if asked) picks, with the pipeline's keys."""
    with Parallel(n_jobs=settings.processes) as parallel:
        scores, _ = _inner_scores(parallel, tunable, [_part(data, settings, seed)], settings, seed)
    return _candidates(tunable)[_best(scores[0])]


@single_threaded
def train_classifier(df: pd.DataFrame, tunable: TunableClassifier, settings: TrainSettings, seed: int) -> TrainResult:
    """The held-out estimate over the passes, then the final model: the candidate with the best mean inner
    score over the outer training parts, fitted to all usable rows."""
    data = usable_rows(df)
    y = labels_for(data, settings).to_numpy(dtype=bool)
    pairs, per_pass = outer_splits(data, y, settings, seed)
    parts = [_part(data.iloc[train], settings, seed, data.iloc[test], y[test]) for train, test in pairs]
    candidates = _candidates(tunable)
    with Parallel(n_jobs=settings.processes) as parallel:
        scores, scored = _inner_scores(parallel, tunable, parts, settings, seed)
        best = [_best(part_scores) for part_scores in scores]
        chosen = _best(scores.mean(axis=0))
        # The best out-of-bag fit is the part's model, unless a tuned cut must wrap it: then it is refitted.
        reuse = scored is not None and settings.decision_threshold == "default"
        refits = [] if reuse else list(zip(parts, best))
        refits.append((_part(data, settings, seed), chosen))
        fitted = parallel(delayed(_refit)(clone(tunable.pipeline).set_params(**candidates[index]), part, settings,
                                          seed) for part, index in refits)
    model = fitted.pop()[0]
    held_out = [scored[i][index] for i, index in enumerate(best)] if reuse else [rows for _, rows in fitted]
    predictions = pd.concat([rows.assign(held_out_pass=number // per_pass) for number, rows in enumerate(held_out)],
                            ignore_index=True)
    per_pass_metrics = [scored_metrics(rows) for _, rows in predictions.groupby("held_out_pass")]
    metrics: dict[str, float] = {}
    for name in per_pass_metrics[0]:
        values = np.array([m[name] for m in per_pass_metrics])
        metrics[f"{name}_mean"] = float(values.mean())
        metrics[f"{name}_std"] = float(values.std())
    rows_fitted = 2 * int(pd.Series(y).value_counts().min()) if settings.balance else len(data)
    metrics.update(rows=float(len(data)), rows_fitted=float(rows_fitted), passes=float(len(per_pass_metrics)),
                   cv_best_score=float(scores.mean(axis=0)[chosen]))
    if isinstance(model, FixedThresholdClassifier):
        metrics["decision_threshold"] = float(model.threshold)
    best_params = {key.removeprefix("classifier__"): value for key, value in candidates[chosen].items()}
    return TrainResult(model, metrics, best_params, predictions)


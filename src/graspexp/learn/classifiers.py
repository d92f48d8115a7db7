"""Classifiers: each registered name builds a scikit-learn estimator and the grid it is tuned over.

The estimator sits in a pipeline behind the feature set (graspexp.features), so a saved model takes the
dataset's raw columns and computes its features itself. Estimators that compare distances or weigh
features against each other (SVM, logistic regression, MLP, k-NN) get a StandardScaler in between.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any

from sklearn.base import BaseEstimator
from sklearn.compose import ColumnTransformer
from sklearn.ensemble import HistGradientBoostingClassifier, RandomForestClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import KNeighborsClassifier
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from graspexp.core.adapters import check_estimator_parameters
from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec, plain
from graspexp.dataset import POSE_COLUMNS
from graspexp.learn.features import select_columns
from graspexp.learn.registries import CLASSIFIERS

Features = Sequence[str] | ColumnTransformer  # column names to pass through as they are, or a feature set
Grid = Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Sequence[Any]]]  # GridSearchCV's param_grid


@dataclass(frozen=True)
class TunableClassifier:
    """An unfitted pipeline and its search grid (GridSearchCV's `param_grid`, keys prefixed for the pipeline)."""

    pipeline: Pipeline
    grid: list[dict[str, list[Any]]]


def _grid(grid: Grid) -> list[dict[str, list[Any]]]:
    """Accept one product grid (a mapping) or a list of them, as GridSearchCV does."""
    grids = [grid] if isinstance(grid, Mapping) else list(grid)
    return [{f"classifier__{key}": list(values) for key, values in g.items()} for g in grids]


def _tunable(estimator: BaseEstimator, features: Features, grid: Any, scale: bool) -> TunableClassifier:
    select = features if isinstance(features, ColumnTransformer) else select_columns(features)
    steps = [("select", select), *([("scale", StandardScaler())] if scale else []), ("classifier", estimator)]
    pipeline = Pipeline(steps)
    tunable = TunableClassifier(pipeline, _grid(grid))
    known = set(pipeline.get_params())
    for g in tunable.grid:
        for key in g:
            if key not in known:
                name = key.removeprefix("classifier__")
                raise ConfigError(f"classifier.grid.{name}", g[key], f"parameters of {type(estimator).__name__}")
    return tunable


@dataclass(frozen=True, kw_only=True)
class ClassifierParameters:
    """What every classifier takes: its estimator's keyword arguments and the grid it is tuned over."""

    params: Annotated[Mapping[str, Any], Spec("keyword arguments of the scikit-learn estimator")] = \
        field(default_factory=dict)
    grid: Annotated[Grid, Spec("GridSearchCV candidates: a mapping of lists, or a list of them (one empty mapping: "
                               "params alone)", allowed="a mapping of parameter names to lists of candidates, or a "
                                                       "list of such mappings")] = field(default_factory=lambda: [{}])


def _classifier(name: str, estimator: type[BaseEstimator], scale: bool,
                fixed: Mapping[str, tuple[Any, str]] | None = None) -> Callable[..., TunableClassifier]:
    """Register `name` as `estimator`, scaled or not. `fixed`: parameters graspexp sets itself, with
    why; `random_state` is always one of them where the estimator has it, drawn from `seed`."""

    def build(features: Features, seed: int, **parameters: Any) -> TunableClassifier:
        p = ClassifierParameters(**parameters)
        # Plain values: an OmegaConf list left in a model (mlp's hidden_layer_sizes) cannot be saved by skops.
        params, grid = plain(p.params), plain(p.grid)
        own = {"random_state": (seed, "from seed")} if "random_state" in estimator().get_params() else {}
        own.update(fixed or {})
        for key, (_, why) in own.items():
            if key in params:
                raise ConfigError(f"classifier.params.{key}", params[key], f"no value: graspexp sets it ({why})")
        unknown = sorted(set(params) - set(estimator().get_params()))
        if unknown:
            options = ", ".join(CLASSIFIERS.names())
            raise ConfigError("classifier.params", dict(params), f"{estimator.__name__} parameters (not {unknown})",
                              f"classifier.type={name!r} takes these params as they are; to switch classifiers choose "
                              f"the option (classifier=NAME, one of {options}), which brings its own params and grid")
        built = estimator(**{key: value for key, (value, _) in own.items()}, **params)
        return _tunable(built, features, grid, scale)

    build.Parameters = ClassifierParameters  # type: ignore[attr-defined]
    build.__name__ = build.__qualname__ = name
    build.__doc__ = f"scikit-learn's {estimator.__name__}{' behind a StandardScaler' if scale else ''}; " \
                    "`params` are its keyword arguments."
    return CLASSIFIERS.register(name)(build)


random_forest = _classifier("random_forest", RandomForestClassifier, scale=False)
hist_gradient_boosting = _classifier("hist_gradient_boosting", HistGradientBoostingClassifier, scale=False)
svm = _classifier("svm", SVC, scale=True,
                  fixed={"probability": (True, "planning ranks grasps by predicted probability")})
logistic_regression = _classifier("logistic_regression", LogisticRegression, scale=True)
mlp = _classifier("mlp", MLPClassifier, scale=True)
knn = _classifier("knn", KNeighborsClassifier, scale=True)


def check_classifier(classifier: Mapping[str, Any], seed: int) -> None:
    """Build it (naming unknown parameters and grid keys), then let scikit-learn judge each value of
    `params` and `grid` alone, so a message names the one bad value rather than the whole set."""
    tunable = CLASSIFIERS.build(classifier, features=list(POSE_COLUMNS), seed=seed)
    if not tunable.grid:
        raise ConfigError("classifier.grid", classifier.get("grid"), "at least one candidate",
                          "e.g. classifier.grid=[{n_estimators:[100]}]")
    estimator = type(tunable.pipeline.named_steps["classifier"])
    values = [("classifier.params", name, value) for name, value in (classifier.get("params") or {}).items()]
    values += [("classifier.grid", key.removeprefix("classifier__"), value)
               for grid in tunable.grid for key, candidates in grid.items() for value in candidates]
    for key, name, value in values:
        try:
            check_estimator_parameters(estimator().set_params(**{name: value}))
        except (TypeError, ValueError) as error:  # its InvalidParameterError is both
            found = re.search(r"must be (.*?)\. Got", str(error))
            raise ConfigError(f"{key}.{name}", value, found.group(1) if found else str(error)) from error

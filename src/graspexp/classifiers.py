"""Classifiers: each registered name builds a scikit-learn estimator and the grid it is tuned over.

The estimator sits in a pipeline behind a column selector, so a saved model takes the dataset's raw
columns and picks its features itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from sklearn.base import BaseEstimator
from sklearn.compose import ColumnTransformer
from sklearn.ensemble import RandomForestClassifier
from sklearn.pipeline import Pipeline

from graspexp.errors import ConfigError
from graspexp.registry import CLASSIFIERS


@dataclass(frozen=True)
class TunableClassifier:
    """An unfitted pipeline and its search grid (GridSearchCV's `param_grid`, keys prefixed for the pipeline)."""

    pipeline: Pipeline
    grid: list[dict[str, list[Any]]]


def _grid(grid: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Sequence[Any]]]) -> list[dict[str, list[Any]]]:
    """Accept one product grid (a mapping) or a list of them, as GridSearchCV does."""
    grids = [grid] if isinstance(grid, Mapping) else list(grid)
    return [{f"classifier__{key}": list(values) for key, values in g.items()} for g in grids]


def _tunable(estimator: BaseEstimator, features: Sequence[str], grid: Any) -> TunableClassifier:
    select = ColumnTransformer([("features", "passthrough", list(features))], remainder="drop")
    pipeline = Pipeline([("select", select), ("classifier", estimator)])
    tunable = TunableClassifier(pipeline, _grid(grid))
    known = set(pipeline.get_params())
    for g in tunable.grid:
        for key in g:
            if key not in known:
                name = key.removeprefix("classifier__")
                raise ConfigError(f"classifier.grid.{name}", g[key], f"parameters of {type(estimator).__name__}")
    return tunable


@CLASSIFIERS.register("random_forest")
def random_forest(params: Mapping[str, Any], grid: Any, features: Sequence[str], seed: int) -> TunableClassifier:
    """scikit-learn's random forest; `params` are its keyword arguments, seeded from `seed`."""
    try:
        estimator = RandomForestClassifier(random_state=seed, **params)
    except TypeError as error:
        raise ConfigError("classifier.params", dict(params), "RandomForestClassifier parameters") from error
    return _tunable(estimator, features, grid)

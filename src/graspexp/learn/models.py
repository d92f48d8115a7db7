"""Saving and loading fitted models with skops, never raw pickle.

Loading trusts skops' defaults (scikit-learn estimators, numpy and builtin primitives) plus the
explicit TRUSTED_TYPES below; a file that asks for any other type is refused before anything in it is
built. MLflow model URIs are downloaded and go through the same check rather than through
mlflow.sklearn, which trusts whatever types the model's own MLmodel file lists.
"""

from __future__ import annotations

import importlib
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mlflow.artifacts
from mlflow.exceptions import MlflowException
from mlflow.models import Model
from sklearn.compose import ColumnTransformer
from sklearn.model_selection import FixedThresholdClassifier
from sklearn.pipeline import Pipeline

from graspexp.core.errors import ConfigError
from graspexp.core.files import atomic_write
from graspexp.dataset import MODEL_INPUT_COLUMNS, SURFACE_PREFIX

# Types beyond skops' defaults that graspexp's classifiers are made of. Add a new classifier's here
# only after reading what `skops.io.get_untrusted_types` reports for one of its saved models.
TRUSTED_TYPES = (
    "graspexp.learn.features.GraspFeatures",  # feature sets rotation, grasp
    "graspexp.learn.geometry.SurfaceFeatures",  # feature set geometry
    "graspexp.features.GraspFeatures",  # the same, in a model saved before the layers moved (see MOVED_MODULES)
    "sklearn.tree._tree.Tree",  # random_forest
    "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor",  # hist_gradient_boosting
    "sklearn.neural_network._stochastic_optimizers.AdamOptimizer",  # mlp, solver=adam
    "sklearn.neural_network._stochastic_optimizers.SGDOptimizer",  # mlp, solver=sgd
    "sklearn.neighbors._kd_tree.KDTree",  # knn, algorithm=auto|kd_tree
    "sklearn.neighbors._ball_tree.BallTree",  # knn, algorithm=ball_tree
    "sklearn.metrics._dist_metrics.EuclideanDistance64",  # knn's default metric
)
# Where the modules a saved model names went when graspexp's layers moved: a model file records each type's
# module path, so one saved before the move asks for the old one.
MOVED_MODULES = {"graspexp.features": "graspexp.learn.features"}
MODEL_URI_SCHEMES = ("runs:/", "models:/", "mlflow-artifacts:/")
KEY = "evaluate.model"


def is_model_uri(source: str | Path) -> bool:
    return str(source).startswith(MODEL_URI_SCHEMES)


SCENE_ATTRIBUTE = "graspexp_scene_"  # the scene a model's training rows were simulated in (graspexp.dataset.SCENE_KEY)


def save_model(model: Pipeline | FixedThresholdClassifier, path: Path) -> Path:
    import skops.io as sio  # here, not at import: a sweep's launching process reads settings and saves no model

    return atomic_write(path, lambda tmp: sio.dump(model, tmp))


OBJECTS_ATTRIBUTE = "graspexp_objects_"  # the objects its training rows were of


def with_scene(model: Pipeline | FixedThresholdClassifier, scene: Mapping[str, Any] | None,
               objects: list[str] | None = None) -> Any:
    """The model, carrying the scene it was trained in and the objects its rows were of (plain data: skops saves it
    with the model, and MLflow too)."""
    setattr(model, SCENE_ATTRIBUTE, None if scene is None else dict(scene))
    setattr(model, OBJECTS_ATTRIBUTE, None if objects is None else sorted(map(str, objects)))
    return model


def model_objects(model: object) -> list[str] | None:
    """The objects a model was trained on (None for one saved before models recorded them)."""
    return getattr(model, OBJECTS_ATTRIBUTE, None)


def generalises(model: object) -> bool:
    """Whether a model may be asked of objects it never saw: one that reads their geometry (a surface feature set),
    or one trained on several objects. A pose model of one object knows that object's frame alone."""
    objects, features = model_objects(model), model_features(model) or []
    return any(column.startswith(SURFACE_PREFIX) for column in features) or (objects is not None and len(objects) > 1)


def model_scene(model: object) -> dict[str, Any] | None:
    """The scene a model carries (None for one saved before models carried one)."""
    return getattr(model, SCENE_ATTRIBUTE, None)


def load_model(source: str | Path) -> Pipeline | FixedThresholdClassifier:
    """A model from a .skops file (`~` is the home folder) or an MLflow model URI, made only of trusted types and
    reading only the grasp features graspexp records (MODEL_INPUT_COLUMNS) or computes from a surface
    (SURFACE_PREFIX), so it can score fresh grasps."""
    if not is_model_uri(source):
        return _load_file(Path(source).expanduser(), str(source))
    with tempfile.TemporaryDirectory() as folder:
        return _load_file(_download(str(source), Path(folder)), str(source))


def _download(uri: str, folder: Path) -> Path:
    try:
        local = Path(mlflow.artifacts.download_artifacts(artifact_uri=uri, dst_path=str(folder)))
        flavor = Model.load(local).flavors.get("sklearn", {})
    except MlflowException as error:
        raise ConfigError(KEY, uri, "an MLflow model URI that exists, e.g. models:/<model id>",
                          error.message) from error
    if flavor.get("serialization_format") != "skops":
        raise ConfigError(KEY, uri, "an MLflow scikit-learn model saved in skops format",
                          "pickled models run code while loading; log it again with serialization_format='skops'")
    return local / flavor["pickled_model"]


def _load_file(path: Path, source: str) -> Pipeline | FixedThresholdClassifier:
    import skops.io as sio

    if not path.is_file():
        raise ConfigError(KEY, source, "an existing .skops model file or an MLflow models:/ or runs:/ URI")
    for old, new in MOVED_MODULES.items():
        sys.modules.setdefault(old, importlib.import_module(new))
    try:
        refused = sorted(set(sio.get_untrusted_types(file=path)) - set(TRUSTED_TYPES))
        model = None if refused else sio.load(path, trusted=list(TRUSTED_TYPES))
    except Exception as error:  # a damaged or foreign file: skops raises many kinds
        raise ConfigError(KEY, source, "a readable skops model file", f"{type(error).__name__}: {error}") from error
    if refused:
        raise ConfigError(KEY, source, f"a model made only of trusted types; refused {refused}",
                          "load only models you made; a new classifier's own types go in graspexp.models.TRUSTED_TYPES")
    _check_features(model, source)
    return model


def model_pipeline(model: object) -> object:
    """The fitted pipeline behind a model: the model itself, or what a tuned decision threshold wraps."""
    return model.estimator_ if isinstance(model, FixedThresholdClassifier) and hasattr(model, "estimator_") else model


def model_features(model: object) -> list[str] | None:
    """The dataset columns a fitted graspexp model reads (its leading column selector's), else None."""
    pipeline = model_pipeline(model)
    if not isinstance(pipeline, Pipeline) or not hasattr(pipeline, "predict_proba"):
        return None
    select = pipeline.steps[0][1]
    if not isinstance(select, ColumnTransformer) or not hasattr(select, "transformers_"):
        return None
    picked = [columns for _, transformer, columns in select.transformers_ if transformer != "drop"]
    return [column for columns in picked for column in ([columns] if isinstance(columns, str) else columns)]


def _check_features(model: object, source: str) -> None:
    features = model_features(model)
    if features is None:
        raise ConfigError(KEY, source, "a fitted graspexp model: a scikit-learn pipeline that selects its columns "
                          "(or one behind a tuned decision threshold)",
                          "train one with stage=train")
    other = [column for column in features if column not in MODEL_INPUT_COLUMNS and
             not column.startswith(SURFACE_PREFIX)]
    if other:
        raise ConfigError(KEY, source,
                          f"a model trained on the grasp features {MODEL_INPUT_COLUMNS}; it also reads {other}",
                          "it was trained on other features; train one on a graspexp dataset with stage=train")

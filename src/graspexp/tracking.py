"""MLflow tracking for one job: one run, stage-prefixed metrics, artifacts, the model.

With `tracking.enabled=false` every call is a no-op, so the stages never ask whether tracking is on.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mlflow
import pandas as pd
import sklearn
import skops
import skops.io as sio
from mlflow.models import infer_signature
from sklearn.pipeline import Pipeline


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Nested config -> {"a.b.c": "value"}, lists kept whole as their string form."""
    flat: dict[str, str] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = str(value)
    return flat


class Tracker:
    """Owns the job's MLflow run between `__enter__` and `__exit__`; an exception marks it FAILED."""

    def __init__(self, uri: str, experiment: str, artifact_root: str | None, enabled: bool = True) -> None:
        self.enabled = enabled
        self.uri = uri
        self.experiment = experiment
        self.artifact_root = artifact_root
        self.run_id: str | None = None

    def start(self, run_name: str, tags: Mapping[str, str], params: Mapping[str, Any]) -> Tracker:
        if not self.enabled:
            return self
        mlflow.set_tracking_uri(self.uri)
        if mlflow.get_experiment_by_name(self.experiment) is None:
            location = None
            if self.artifact_root and not self.uri.startswith(("http://", "https://")):
                location = Path(self.artifact_root).resolve().as_uri()
            mlflow.create_experiment(self.experiment, artifact_location=location)
        run = mlflow.start_run(experiment_id=mlflow.get_experiment_by_name(self.experiment).experiment_id, run_name=run_name)
        self.run_id = run.info.run_id
        mlflow.set_tags(dict(tags))
        mlflow.log_params(flatten(params))
        return self

    def __enter__(self) -> Tracker:
        return self

    def __exit__(self, exc_type: type | None, exc: BaseException | None, tb: object) -> None:
        if not self.enabled or self.run_id is None:
            return
        status = "FINISHED" if exc_type is None else ("KILLED" if exc_type is KeyboardInterrupt else "FAILED")
        mlflow.end_run(status=status)

    def log_metrics(self, stage: str, metrics: Mapping[str, float]) -> dict[str, float]:
        """Log `metrics` as `stage/name` and return them under those names."""
        named = {f"{stage}/{name}": float(value) for name, value in metrics.items()}
        if self.enabled:
                mlflow.log_metrics(named)
        return named

    def log_artifact(self, path: Path, folder: str | None = None) -> None:
        if not self.enabled or not path.exists():
            return
        if path.is_dir():
            mlflow.log_artifacts(str(path), artifact_path=folder or path.name)
        else:
            mlflow.log_artifact(str(path), artifact_path=folder)

    def log_model(self, model: Pipeline, example: pd.DataFrame) -> str | None:
        """Log through mlflow.sklearn (skops format) with a signature; returns the model URI."""
        if not self.enabled:
            return None
        signature = infer_signature(example, model.predict_proba(example)[:, 1])
        info = mlflow.sklearn.log_model(
            model,
            name="model",
            signature=signature,
            input_example=example.head(3),
            serialization_format="skops",
            skops_trusted_types=sio.get_untrusted_types(data=sio.dumps(model)),
            pip_requirements=[f"scikit-learn=={sklearn.__version__}", f"skops=={skops.__version__}"],
        )
        return info.model_uri

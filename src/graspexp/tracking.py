"""MLflow tracking: one run per job (stage-prefixed metrics, artifacts, the model) and the store behind it.

With `tracking.enabled=false` every call is a no-op, so the stages never ask whether tracking is on.
A job leaves no MLflow state behind (no active run, the tracking URI as it found it), because a joblib
worker runs one job after another in the same process.
"""

from __future__ import annotations

import urllib.error
import urllib.request
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import mlflow
import pandas as pd
import sklearn
import skops
import skops.io as sio
from mlflow.entities import Run
from mlflow.environment_variables import MLFLOW_TRACKING_URI
from mlflow.models import infer_signature
from sklearn.model_selection import FixedThresholdClassifier
from sklearn.pipeline import Pipeline

from graspexp.errors import ConfigError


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


def is_server(uri: str) -> bool:
    return uri.startswith(("http://", "https://"))


def check_reachable(uri: str, timeout: float = 5.0) -> None:
    """Fail at once, naming the URI, if a tracking server does not answer: MLflow's client retries for minutes."""
    if not is_server(uri):
        return
    try:
        urllib.request.urlopen(f"{uri.rstrip('/')}/health", timeout=timeout).close()
    except urllib.error.HTTPError:
        return  # something answered; MLflow reports anything else itself
    except OSError as error:  # URLError, refused, timeout
        reason = getattr(error, "reason", error)
        raise ConfigError("tracking.uri", uri, f"a reachable MLflow tracking server (got: {reason})") from error


class Tracker:
    """Owns the job's MLflow run between `start` and `__exit__`; an exception marks it FAILED."""

    def __init__(self, uri: str, experiment: str, artifact_root: str | None, enabled: bool = True) -> None:
        self.enabled = enabled
        self.uri = uri
        self.experiment = experiment
        self.artifact_root = artifact_root
        self.run_id: str | None = None
        self._previous_uri: str | None = None

    @classmethod
    def from_config(cls, tracking: Mapping[str, Any]) -> Tracker:
        """From the `tracking` config node."""
        return cls(str(tracking["uri"]), str(tracking["experiment"]), tracking.get("artifact_root"),
                   enabled=bool(tracking["enabled"]))

    @property
    def client(self) -> mlflow.MlflowClient:
        """A client bound to this tracker's URI, for runs other than the job's own (a sweep's parent)."""
        return mlflow.MlflowClient(self.uri)

    def experiment_id(self) -> str:
        """The experiment's id, creating it (and a fresh SQLite store) on first use."""
        check_reachable(self.uri)
        client = self.client
        found = client.get_experiment_by_name(self.experiment)
        if found is not None:
            return found.experiment_id
        location = None
        if self.artifact_root and not is_server(self.uri):  # a server decides where its artifacts go
            location = Path(self.artifact_root).resolve().as_uri()
        return client.create_experiment(self.experiment, artifact_location=location)

    def start(self, run_name: str, tags: Mapping[str, str], params: Mapping[str, Any],
              parent_run_id: str | None = None) -> Tracker:
        """Open the job's run, a child of `parent_run_id` in a sweep; use as `with tracker.start(...):`."""
        if not self.enabled:
            return self
        experiment_id = self.experiment_id()
        self._previous_uri = MLFLOW_TRACKING_URI.get()  # set_tracking_uri mirrors the URI here; None: never set
        mlflow.set_tracking_uri(self.uri)
        try:
            run = mlflow.start_run(experiment_id=experiment_id, run_name=run_name, parent_run_id=parent_run_id,
                                   tags=dict(tags))
            self.run_id = run.info.run_id
            mlflow.log_params(flatten(params))
        except BaseException:
            self._close("FAILED")
            raise
        return self

    def __enter__(self) -> Tracker:
        return self

    def __exit__(self, exc_type: type | None, exc: BaseException | None, tb: object) -> None:
        if not self.enabled or self.run_id is None:
            return
        self._close("FINISHED" if exc_type is None else ("KILLED" if exc_type is KeyboardInterrupt else "FAILED"))

    def _close(self, status: str) -> None:
        try:
            mlflow.end_run(status=status)  # a no-op if start_run itself failed
        finally:
            mlflow.set_tracking_uri(self._previous_uri)  # None unsets it again
            self.run_id = None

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

    def log_files_to(self, run_id: str, paths: Iterable[Path], folder: str) -> None:
        """Log files to another run (a sweep's parent) without making it active or changing its status."""
        client = self.client
        for path in paths:
            client.log_artifact(run_id, str(path), artifact_path=folder)

    def search(self, experiment_id: str, filter_string: str = "") -> list[Run]:
        """Every run of the experiment matching `filter_string` (MLflow search syntax), all pages."""
        client, runs, token = self.client, [], None
        while True:
            page = client.search_runs([experiment_id], filter_string, max_results=1000, page_token=token)
            runs.extend(page)
            token = page.token
            if not token:
                return runs

    def log_model(self, model: Pipeline | FixedThresholdClassifier, example: pd.DataFrame) -> str | None:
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

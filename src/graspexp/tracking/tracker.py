"""MLflow tracking: one run per job (stage-prefixed metrics, artifacts, the model) and the store behind it.

Logging calls made while no run is open (`tracking.enabled=false`, or a stage that opens none) do nothing,
so the stages never ask whether tracking is on. A lost server is a TrackingFault naming it.
A job leaves no MLflow state behind (no active run, the tracking URI as it found it), because a joblib
worker runs one job after another in the same process.
"""

from __future__ import annotations

import functools
import logging
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterable, Mapping
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar
from urllib.parse import urlsplit

import mlflow
import requests
from mlflow.entities import Metric, Run
from mlflow.environment_variables import MLFLOW_TRACKING_URI
from mlflow.exceptions import MlflowException

from graspexp.core.errors import ConfigError, TrackingFault
from graspexp.core.settings import Spec
from graspexp.core.signals import held_interrupts

if TYPE_CHECKING:  # the sweep callback imports this module: naming and parent runs need no learning libraries
    import pandas as pd

F = TypeVar("F", bound=Callable[..., Any])

# MLflow's two lines as it creates a store's tables ("Creating initial MLflow database tables...") would land in the
# collection's progress bar: its trials run while the job's run opens (graspexp.stages). Its warnings still show.
logging.getLogger("mlflow.store.db.utils").setLevel(logging.WARNING)


TRACKING_URIS = ("sqlite:///path/to/mlflow.db, http(s)://host[:port], postgresql, mysql or "
                 "mssql[+driver]://host/database, or databricks[://profile]")
DATABASES = ("postgresql", "mysql", "mssql")  # MLflow's SQLAlchemy stores besides SQLite; each needs a host


def check_uri(uri: str) -> None:
    """A ConfigError naming `tracking.uri` unless MLflow has a store for its scheme and the URI names one (MLflow's
    own answer is a traceback at its first call). Its deprecated file store (a path, or file:) is not used."""
    parts = urlsplit(uri)
    scheme = "databricks" if uri == "databricks" else parts.scheme.split("+")[0]  # SQLAlchemy's <scheme>+<driver>
    if scheme in ("", "file") or len(scheme) == 1:  # a path (one letter: a Windows drive), or a file: URI
        raise ConfigError("tracking.uri", uri, TRACKING_URIS, "a path is MLflow's deprecated file store, which "
                          "graspexp does not use; sqlite:///path/to/mlflow.db keeps the runs in one file")
    try:
        parts.port  # noqa: B018 - reading it parses it
    except ValueError:  # a port that is not a number
        raise ConfigError("tracking.uri", uri, TRACKING_URIS, f"the port of {parts.netloc!r} is not a number") from None
    if scheme == "sqlite":  # sqlite:///<relative path> or sqlite:////<absolute path>; sqlite:// alone is in memory
        usable = uri.split(":", 1)[1].startswith("///") and len(parts.path) > 1
    elif scheme in ("http", "https", *DATABASES):
        usable = bool(parts.hostname)
    else:
        usable = scheme == "databricks"
    if not usable:
        raise ConfigError("tracking.uri", uri, TRACKING_URIS)


@dataclass(frozen=True)
class TrackingSettings:
    """Where runs are logged. A local store is a SQLite file; a server is an http(s) URI."""

    uri: Annotated[str, Spec("the tracking store: a SQLite file, a tracking server, a database (conf/config.yaml: "
                             "the SQLite file under paths.outputs)", allowed=TRACKING_URIS)]
    enabled: Annotated[bool, Spec("log runs to MLflow")] = True
    experiment: Annotated[str, Spec("the MLflow experiment runs are logged to")] = "graspexp"
    artifact_root: Annotated[str | None, Spec("where a new experiment on a local store keeps its artifacts")] = None

    def __post_init__(self) -> None:
        check_uri(self.uri)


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


def lost_server(error: BaseException) -> str | None:
    """Why the tracking server stopped answering, if that is what `error` is; None for any other error.

    MLflow wraps the connection error or timeout of its HTTP client in an MlflowException; the innermost
    cause (e.g. `[Errno 111] Connection refused`) is what the user needs.
    """
    if not isinstance(error, (MlflowException, requests.RequestException)):
        return None
    chain, link = [], error
    while link is not None:
        chain.append(link)
        link = link.__cause__ or link.__context__
    if not any(isinstance(link, (requests.ConnectionError, requests.Timeout)) for link in chain):
        return None
    return " ".join(str(chain[-1]).split()) or type(chain[-1]).__name__


def _server_call(method: F) -> F:
    """A Tracker method whose lost server is a TrackingFault naming it, not MLflow's traceback."""

    @functools.wraps(method)
    def call(self: Tracker, *args: Any, **kwargs: Any) -> Any:
        try:
            return method(self, *args, **kwargs)
        except (MlflowException, requests.RequestException) as error:
            reason = lost_server(error)
            if reason is None:
                raise
            raise TrackingFault(f"lost the tracking server at {self.uri} ({reason})") from error

    return call  # type: ignore[return-value]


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
    def from_settings(cls, tracking: TrackingSettings) -> Tracker:
        return cls(tracking.uri, tracking.experiment, tracking.artifact_root, enabled=tracking.enabled)

    @property
    def client(self) -> mlflow.MlflowClient:
        """A client bound to this tracker's URI, for runs other than the job's own (a sweep's parent)."""
        return mlflow.MlflowClient(self.uri)

    @_server_call
    def experiment_id(self) -> str:
        """The experiment's id, creating it (and a fresh store) on first use."""
        check_reachable(self.uri)
        with self._whole():
            client = self.client
            found = client.get_experiment_by_name(self.experiment)
            if found is not None:
                return found.experiment_id
            location = None
            if self.artifact_root and not is_server(self.uri):  # a server decides where its artifacts go
                location = Path(self.artifact_root).resolve().as_uri()
            return client.create_experiment(self.experiment, artifact_location=location)

    def _whole(self) -> AbstractContextManager[None]:
        """Ctrl-C held back until the block is done, over a database (SQLite's included): a fresh store's migrations
        broken off halfway leave a store no later run can open. A server's store is the server's."""
        return nullcontext() if is_server(self.uri) else held_interrupts()

    @_server_call
    def start(self, run_name: str, tags: Mapping[str, str], params: Mapping[str, Any],
              parent_run_id: str | None = None) -> Tracker:
        """Open the job's run, a child of `parent_run_id` in a sweep; use as `with tracker.start(...):`. Ctrl-C while
        it opens (the collection's trials run meanwhile) ends it KILLED once it is open (_whole)."""
        if not self.enabled:
            return self
        self._previous_uri = MLFLOW_TRACKING_URI.get()  # set_tracking_uri mirrors the URI here; None: never set
        try:
            with self._whole():
                experiment_id = self.experiment_id()
                mlflow.set_tracking_uri(self.uri)
                run = mlflow.start_run(experiment_id=experiment_id, run_name=run_name, parent_run_id=parent_run_id,
                                       tags=dict(tags))
                self.run_id = run.info.run_id
                mlflow.log_params(flatten(params))
        except BaseException as error:
            self._close("KILLED" if isinstance(error, KeyboardInterrupt) else "FAILED")
            raise
        return self

    def __enter__(self) -> Tracker:
        return self

    def __exit__(self, exc_type: type | None, exc: BaseException | None, tb: object) -> None:
        if not self.enabled or self.run_id is None:
            return
        self._close("FINISHED" if exc_type is None else ("KILLED" if exc_type is KeyboardInterrupt else "FAILED"))

    @_server_call
    def _close(self, status: str) -> None:
        try:
            mlflow.end_run(status=status)  # a no-op if start_run itself failed
        finally:
            mlflow.set_tracking_uri(self._previous_uri)  # None unsets it again
            self.run_id = None

    @_server_call
    def log_metrics(self, stage: str, metrics: Mapping[str, float]) -> dict[str, float]:
        """Log `metrics` as `stage/name` and return them under those names."""
        named = {f"{stage}/{name}": float(value) for name, value in metrics.items()}
        if self.run_id is not None:
            mlflow.log_metrics(named)
        return named

    @_server_call
    def log_artifact(self, path: Path, folder: str | None = None) -> None:
        if self.run_id is None or not path.exists():
            return
        if path.is_dir():
            mlflow.log_artifacts(str(path), artifact_path=folder or path.name)
        else:
            mlflow.log_artifact(str(path), artifact_path=folder)

    @_server_call
    def log_files_to(self, run_id: str, paths: Iterable[Path], folder: str) -> None:
        """Log files to another run (a sweep's parent) without making it active or changing its status."""
        client = self.client
        for path in paths:
            client.log_artifact(run_id, str(path), artifact_path=folder)

    @_server_call
    def log_metrics_to(self, run_id: str, metrics: Mapping[str, float]) -> None:
        """Log metrics to another run (a sweep's parent) without making it active or changing its status."""
        stamp = int(time.time() * 1000)
        self.client.log_batch(run_id, metrics=[Metric(key, float(value), stamp, 0) for key, value in metrics.items()])

    @_server_call
    def search(self, experiment_id: str, filter_string: str = "") -> list[Run]:
        """Every run of the experiment matching `filter_string` (MLflow search syntax), all pages."""
        client, runs, token = self.client, [], None
        while True:
            page = client.search_runs([experiment_id], filter_string, max_results=1000, page_token=token)
            runs.extend(page)
            token = page.token
            if not token:
                return runs

    @_server_call
    def log_model(self, model: Any, example: pd.DataFrame) -> str | None:
        """Log a fitted scikit-learn model through mlflow.sklearn (skops format) with a signature; returns its URI."""
        if self.run_id is None:
            return None
        import mlflow.sklearn
        import skops.io as sio
        from mlflow.models import infer_signature

        signature = infer_signature(example, model.predict_proba(example)[:, 1])
        info = mlflow.sklearn.log_model(
            model,
            name="model",
            signature=signature,
            input_example=example.head(3),
            serialization_format="skops",
            skops_trusted_types=sio.get_untrusted_types(data=sio.dumps(model)),
            pip_requirements=[f"scikit-learn=={version('scikit-learn')}", f"skops=={version('skops')}"],
        )
        return info.model_uri

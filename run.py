"""graspexp entry point: `python run.py gripper=three object=duck` (see README)."""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from graspexp.errors import ConfigError

if TYPE_CHECKING:
    from omegaconf import DictConfig

# Hydra, the pipeline and MLflow are imported inside the functions, so in the parent only: collection
# workers are spawned processes, and each one re-imports this script before its first trial.

log = logging.getLogger("graspexp")


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _lost_server(error: Exception) -> str | None:
    """Why the tracking server stopped answering, if that is what `error` is; a fault, not a config mistake.

    MLflow wraps the connection error or timeout of its HTTP client in an MlflowException; the innermost
    cause (e.g. `[Errno 111] Connection refused`) is what the user needs.
    """
    import requests
    from mlflow.exceptions import MlflowException

    if not isinstance(error, (MlflowException, requests.RequestException)):
        return None
    chain, link = [], error
    while link is not None:
        chain.append(link)
        link = link.__cause__ or link.__context__
    if not any(isinstance(link, (requests.ConnectionError, requests.Timeout)) for link in chain):
        return None
    return " ".join(str(chain[-1]).split()) or type(chain[-1]).__name__


def main(cfg: DictConfig) -> float | None:
    from hydra.core.hydra_config import HydraConfig

    from graspexp.pipeline import run
    from graspexp.sweep import record_failure, record_interrupt, sweep_job

    hydra_cfg = HydraConfig.get()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _interrupt)  # a scheduler's SIGTERM ends the job like Ctrl-C
    job = sweep_job(hydra_cfg)
    try:
        metrics = run(cfg, Path(hydra_cfg.runtime.output_dir), job)
    except KeyboardInterrupt:
        # Finished chunks are on disk and the MLflow run is KILLED (and its sweep's); say how to pick up.
        if job is not None:
            record_interrupt(cfg, job)
        print(f"interrupted: finished grasps are kept in {hydra_cfg.runtime.output_dir}/chunks; resume with the "
              "same command plus collect.resume=true", file=sys.stderr)
        sys.exit(130)
    except ConfigError as error:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        log.error("%s", error)
        print(f"error: {error}", file=sys.stderr)
        if job is None:
            sys.exit(2)
        record_failure(cfg, job, error)  # a sweep goes on: the job shows as a FAILED child run
        return None
    except Exception as error:
        if job is None:
            reason = _lost_server(error)
            if reason is None or os.environ.get("HYDRA_FULL_ERROR") == "1":
                raise
            message = (f"lost the tracking server at {cfg.tracking.uri} ({reason}); finished grasps are kept in "
                       f"{hydra_cfg.runtime.output_dir}/chunks; rerun with collect.resume=true")
            log.error("%s", message)
            print(f"error: {message}", file=sys.stderr)
            sys.exit(1)
        log.exception("sweep job %d failed", job.number)
        record_failure(cfg, job, error)
        return None
    return metrics.get("eval/balanced_accuracy")


if __name__ == "__main__":
    import hydra

    hydra.main(version_base="1.3", config_path="conf", config_name="config")(main)()

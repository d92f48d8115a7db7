"""The command line's task wrapper: run one Hydra job, and answer whatever stops it the way its kind asks.

A mistake the user can act on (a bad config value, a full disk, a lost server) is one line on stderr and
its own exit status; Ctrl-C or a scheduler's SIGTERM keeps the finished grasps and says how to resume. In a
sweep the job is recorded FAILED under the sweep's parent run and the sweep goes on. Anything else is a bug
and keeps its traceback. Hydra, the stages and MLflow are imported inside `main`, so only in the process
that runs the job: collection workers are spawned processes that re-import run.py before their first trial.
"""

from __future__ import annotations

import gc
import logging
import shutil
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from graspexp.core.errors import ConfigError, GraspexpError, RunFault
from graspexp.core.settings import share_cores

if TYPE_CHECKING:
    from omegaconf import DictConfig

log = logging.getLogger("graspexp")
INTERRUPTED = 130  # the shell's status for a process ended by SIGINT
# A side-by-side sweep's launcher may end its workers before their jobs say what they kept: the sweep says it once.
SWEEP_KEPT = ": each job's finished grasps are kept in its folder's chunks/; resume with the same command plus " \
             "collect.resume=true"


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def entry(config_dir: Path) -> None:
    """run.py's body: Hydra parses the command line and composes `config_dir` over the settings' schemas."""
    import hydra

    from graspexp.config import check_keys, plugins_in, register_schemas
    from graspexp.core.registry import import_plugins

    try:
        import_plugins(plugins_in(sys.argv[1:]))  # their types' schemas, which their options name, before Hydra
        register_schemas()
        check_keys(sys.argv[1:], config_dir)
        hydra.main(version_base="1.3", config_path=str(config_dir), config_name="config")(main)()
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(error.exit_status)
    except KeyboardInterrupt:  # before a job starts, or in a multirun's parent
        print(f"interrupted{SWEEP_KEPT if _multirun(sys.argv[1:]) else ''}", file=sys.stderr)
        sys.exit(INTERRUPTED)
    finally:
        _freeze_heap()  # a multirun's parent too


def main(cfg: DictConfig) -> float | None:
    """Run the job Hydra composed; returns the metric a sweeper optimises (eval balanced accuracy)."""
    from hydra.core.hydra_config import HydraConfig

    from graspexp.config import set_sections
    from graspexp.launcher import jobs_at_once
    from graspexp.stages import run
    from graspexp.tracking.sweep import record_failure, record_interrupt, sweep_job

    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _interrupt)  # a scheduler's SIGTERM ends the job like Ctrl-C
    job = sweep_job(hydra_cfg)
    folder = {"run": run_dir}  # renamed by the job when it runs another scene than the configured one

    def resume() -> str:
        return f"finished grasps are kept in {folder['run']}/chunks; resume with the same command plus " \
               "collect.resume=true"

    share_cores(jobs_at_once(hydra_cfg))
    chosen = set_sections(hydra_cfg.overrides.task)  # which a file's scene does not replace (graspexp.stages.scene)
    try:
        return run(cfg, run_dir, job, chosen, lambda path: folder.update(run=path)).get("eval/balanced_accuracy")
    except KeyboardInterrupt:
        if job is not None:
            record_interrupt(cfg, job)  # the MLflow run is KILLED already; so is its sweep now
        print(f"interrupted: {resume()}", file=sys.stderr)
        sys.exit(INTERRUPTED)
    except GraspexpError as error:
        message = f"{error}; {resume()}" if isinstance(error, RunFault) and error.resumable else str(error)
        _log_to_file(message)  # the terminal shows it once, as the error: line
        print(f"error: {message}", file=sys.stderr)
        if job is None:
            if isinstance(error, ConfigError):
                _remove_unused(run_dir)
            sys.exit(error.exit_status)
        record_failure(cfg, job, error)  # a sweep goes on: the job shows as a FAILED child run
    except Exception as error:
        if job is None:
            raise  # a bug: its traceback is what is needed
        log.exception("sweep job %d failed", job.number)
        record_failure(cfg, job, error)
    finally:
        _freeze_heap()
    return None


def _multirun(arguments: list[str]) -> bool:
    return any(argument in ("-m", "--multirun") or argument.startswith("hydra.mode=MULTIRUN")
               for argument in arguments)


def _freeze_heap() -> None:
    """Collect what the job left and freeze the rest (modules, caches) out of the garbage collector's reach: the
    interpreter's exit then skips the collections it runs over all of it while tearing the modules down, 2-3 s
    after a job on 2 cores, in run.py and in each joblib worker a sweep waits for. The next job's garbage is
    still collected."""
    gc.collect()
    gc.freeze()


def _log_to_file(message: str) -> None:
    """An ERROR record in the job's log file only (Hydra's file handler), not on the terminal."""
    record = log.makeRecord(log.name, logging.ERROR, __file__, 0, message, None, None)
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.FileHandler):
            handler.handle(record)


def _remove_unused(run_dir: Path) -> None:
    """A single run's folder that a config error left with nothing but Hydra's record of it."""
    if run_dir.is_dir() and {path.name for path in run_dir.iterdir()} <= {".hydra", "run.log"}:
        shutil.rmtree(run_dir)

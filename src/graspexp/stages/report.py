"""The report stage: compare finished runs (a sweep's, or the experiment's) in report.md and report.png."""

from __future__ import annotations

import logging

from graspexp.core.errors import ConfigError
from graspexp.stages.job import Job
from graspexp.stages.stage import STAGES, Stage
from graspexp.tracking.report import ReportSettings, report_sweep, write_report

log = logging.getLogger("graspexp")


def report(job: Job) -> None:
    """`report.sweep`'s report, logged to its parent run, or the whole experiment's, in a run of its own."""
    s, tracker = job.settings, job.tracker
    if not tracker.enabled:
        raise ConfigError("tracking.enabled", False, "true: the report reads its runs from MLflow")
    if s.report.sweep is not None:
        written = report_sweep(tracker, s.report.sweep, job.run_dir)
    else:
        written = write_report(tracker, None, job.run_dir)
        with tracker.start(f"report-{tracker.experiment}", {"stage": "report"}, {"report": s.config["report"]}):
            for path in written.files:
                tracker.log_artifact(path, "report")
    job.metrics["report/runs"] = float(len(written.rows))
    log.info("report of %d runs: %s", len(written.rows), written.markdown)


STAGE = STAGES.register("report")(Stage(
    "report", "reads finished runs from MLflow and compares them", report, sections={"report": ReportSettings},
    writes=("report.md", "report.png"), scene=False, opens_run=False))

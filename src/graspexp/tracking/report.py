"""The comparison report: an experiment's runs, or one sweep's, side by side as Markdown and a PNG chart.

Its two tables have the shape of the seed report's tables 2 and 3: per gripper-object combination the
held-out split metrics (mean ± std over `train.splits`), then accuracy on fresh grasps next to the
majority-class baseline a model has to beat to be worth anything.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
from matplotlib.figure import Figure
from mlflow.entities import Run
from mlflow.exceptions import MlflowException
from mlflow.utils.validation import MAX_TAG_VAL_LENGTH

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.tracking.naming import SWEPT_PARAMS
from graspexp.tracking.tracker import Tracker, check_reachable

SPLIT_METRICS = {"Accuracy": "train/accuracy", "Precision": "train/precision", "Recall": "train/recall"}
FRESH_METRICS = {"Grasps": "eval/grasps", "Accuracy": "eval/accuracy", "Majority baseline": "eval/majority_baseline",
                 "Balanced accuracy": "eval/balanced_accuracy"}
COLLECT_METRICS = {"Grasps": "collect/grasps", "Success rate": "collect/success_rate",
                   "Coverage": "collect/coverage"}  # shown when some run measured coverage (collect.coverage_reference)
# Shown when some run evaluated on an object set (planning on held-out objects), the pose-only baseline's beside.
NOVEL_METRICS = {"Objects": "eval/objects", "ROC AUC": "eval/roc_auc", "Top-1 success": "eval/top_1_success",
                 "Top-1 of the oracle's objects": "eval/top_1_success_of_oracle", "Random pick": "eval/base_rate",
                 "Oracle": "eval/oracle", "Baseline ROC AUC": "eval_baseline/roc_auc",
                 "Baseline top-1": "eval_baseline/top_1_success",
                 "Baseline top-1 of the oracle's": "eval_baseline/top_1_success_of_oracle"}
# Shown when some run cleared tables (stage=declutter): grasp success rate and percent cleared per planner.
DECLUTTER_METRICS = {f"{planner.capitalize()} {figure.upper()}": f"declutter/{planner}_{figure}"
                     for planner in ("model", "random", "highest") for figure in ("gsr", "dr")}
MISSING = "n/a"
# What a person looks at first: each job logs these again as `Headline/<stage>_<name>` (before the stage's own: the
# compare view's plot takes a run's first logged metric), and a sweep's parent their means over its finished jobs.
# MLflow's chart view orders its sections by code point, upper case first: this section opens it, for the jobs and
# (folded or not) for the sweep.
# A study of held-out objects logs its planning figures (top-1 against the oracle, the random pick and the pose-only
# baseline) beside them.
HEADLINE = ("collect/success_rate", "train/accuracy_mean", "eval/balanced_accuracy", "eval/accuracy",
            "eval/majority_baseline", "eval/roc_auc", "eval/top_k_success", "eval/top_1_success",
            "eval/top_1_success_of_oracle", "eval/base_rate", "eval_baseline/top_1_success",
            "eval_baseline/top_1_success_of_oracle", "declutter/model_gsr", "declutter/model_dr",
            "declutter/random_gsr", "declutter/random_dr", "declutter/highest_gsr", "declutter/highest_dr")
HEADLINE_SECTION = "Headline"
NOTE_TAG = "mlflow.note.content"  # a run's description on its page in the MLflow UI


@dataclass(frozen=True)
class ReportSettings:
    """stage=report compares finished runs: one sweep's (`sweep`, its parent run id) or the experiment's."""

    sweep: Annotated[str | None, Spec("a sweep's parent run id: its jobs, the report logged to the parent; null: "
                                      "the whole experiment")] = None
    after_sweep: Annotated[bool, Spec("a multirun writes its report when its last job ends, onto its parent "
                                      "run")] = True


@dataclass(frozen=True)
class Row:
    """One compared run: its combination, what sets it apart from other runs of that combination, its metrics."""

    gripper: str
    object: str
    variant: str
    metrics: Mapping[str, float]

    @property
    def label(self) -> str:
        combination = f"{self.gripper}-{self.object}"
        return f"{combination} ({self.variant})" if self.variant else combination


@dataclass(frozen=True)
class Report:
    rows: list[Row]
    markdown: Path
    chart: Path

    @property
    def files(self) -> tuple[Path, Path]:
        return self.markdown, self.chart


def _combination(run: Run) -> tuple[str, str]:
    return run.data.tags.get("gripper", "?"), run.data.tags.get("object", "?")


def _variant(run: Run, group: Sequence[Run]) -> str:
    """The params in which `run` differs from the other runs of its combination (a sweep's swept values)."""
    if len(group) == 1:
        return ""
    keys = sorted(key for key in set().union(*(other.data.params for other in group))
                  if not key.startswith(f"{SWEPT_PARAMS}."))  # copies of the swept config keys
    differing = [key for key in keys if len({other.data.params.get(key) for other in group}) > 1]
    return ", ".join(f"{key}={run.data.params.get(key)}" for key in differing) or f"run {run.info.run_id[:8]}"


def _which(run: Run) -> str:
    tags = run.data.tags
    if "sweep.job" in tags:
        return f"(job {tags['sweep.job']}: `{tags.get('sweep.overrides', '')}`)"
    return f"(run {run.info.run_id})"


def compared_rows(runs: Sequence[Run]) -> list[Row]:
    """The finished runs with train, fresh-grasp or declutter metrics, by combination, then in the order they started."""
    done = [run for run in runs if run.info.status == "FINISHED"
            and any(name in run.data.metrics for name in ("train/accuracy_mean", "eval/accuracy",
                                                          *DECLUTTER_METRICS.values()))]
    done.sort(key=lambda run: (*_combination(run), run.info.start_time))
    groups: dict[tuple[str, str], list[Run]] = {}
    for run in done:
        groups.setdefault(_combination(run), []).append(run)
    return [Row(*combination, _variant(run, group), dict(run.data.metrics))
            for combination, group in groups.items() for run in group]


def _number(value: float | None, digits: int = 3) -> str:
    return MISSING if value is None or math.isnan(value) else f"{value:.{digits}f}"


def _mean_std(metrics: Mapping[str, float], name: str) -> str:
    mean, std = metrics.get(f"{name}_mean"), metrics.get(f"{name}_std")
    return MISSING if mean is None else f"{_number(mean)} ± {_number(std)}"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = [header, ["---"] * len(header), *rows]
    return "\n".join(f"| {' | '.join(line)} |" for line in lines)


def render_markdown(title: str, rows: Sequence[Row], left_out: Sequence[str], chart_name: str) -> str:
    with_variant = any(row.variant for row in rows)
    keys = ["Gripper", "Object", *(["Variant"] if with_variant else [])]

    def key(row: Row) -> list[str]:
        return [row.gripper, row.object, *([row.variant or "-"] if with_variant else [])]

    splits = _table([*keys, *(f"{name} (mean ± std)" for name in SPLIT_METRICS)],
                    [[*key(row), *(_mean_std(row.metrics, m) for m in SPLIT_METRICS.values())] for row in rows])
    fresh = _table([*keys, *FRESH_METRICS],
                   [[*key(row), *(_number(row.metrics.get(m), 0 if m == "eval/grasps" else 3)
                                  for m in FRESH_METRICS.values())] for row in rows])
    parts = [
        f"# {title}",
        f"{len(rows)} runs compared.",
        "## Held-out parts of the training data (mean ± std over the repeats or splits of train.scheme)",
        splits,
        "## Fresh simulated grasps, against always guessing the majority label",
        fresh,
        f"![train and fresh-grasp accuracy per run]({chart_name})",
    ]
    if any("collect/coverage" in row.metrics for row in rows):
        parts.insert(-1, "## The collected grasps: success rate, and coverage of the reference's successful grasps")
        parts.insert(-1, _table([*keys, *COLLECT_METRICS], [[*key(row), *(_number(row.metrics.get(m), 0 if m ==
                                "collect/grasps" else 3) for m in COLLECT_METRICS.values())] for row in rows]))
    if any("eval/top_1_success" in row.metrics for row in rows):
        parts.insert(-1, "## Planning on held-out objects: the candidate ranked first on each, against a random pick, "
                         "the oracle (a candidate succeeds) and the pose-only baseline")
        parts.insert(-1, _table([*keys, *NOVEL_METRICS], [[*key(row), *(_number(row.metrics.get(m), 0 if m ==
                                "eval/objects" else 3) for m in NOVEL_METRICS.values())] for row in rows]))
    if any(name in row.metrics for row in rows for name in DECLUTTER_METRICS.values()):
        parts.insert(-1, "## Clearing tables: grasp success rate (GSR) and percent cleared (DR) per planner")
        parts.insert(-1, _table([*keys, *DECLUTTER_METRICS], [[*key(row), *(_number(row.metrics.get(m))
                                for m in DECLUTTER_METRICS.values())] for row in rows]))
    if left_out:
        parts.append("Left out, did not finish:\n\n" + "\n".join(f"- {entry}" for entry in left_out))
    return "\n\n".join(parts) + "\n"


def save_chart(rows: Sequence[Row], title: str, path: Path) -> Path:
    """Grouped bars per run: train-split accuracy (with its std), fresh-grasp accuracy, the majority baseline."""
    x, width = np.arange(len(rows)), 0.38

    def metric(name: str) -> list[float]:
        return [row.metrics.get(name, math.nan) for row in rows]

    fig = Figure(figsize=(max(5.0, 1.4 * len(rows) + 2.0), 4.5))  # no pyplot: no global figure state, no GUI
    ax = fig.subplots()
    ax.bar(x - width / 2, metric("train/accuracy_mean"), width, yerr=metric("train/accuracy_std"), capsize=3,
           label="train splits (mean ± std)")
    ax.bar(x + width / 2, metric("eval/accuracy"), width, label="fresh grasps")
    ax.scatter(x + width / 2, metric("eval/majority_baseline"), marker="_", s=500, color="black", zorder=3,
               label="majority baseline")
    ax.set_xticks(x, [row.label for row in rows], rotation=20, ha="right")
    ax.set_ylim(0.0, 1.2)  # headroom for the legend above the bars
    ax.set_yticks(np.linspace(0.0, 1.0, 6))
    ax.set_ylabel("accuracy")
    ax.set_title(title)
    ax.legend(loc="upper center", ncol=3, fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path


def _runs(tracker: Tracker, sweep: str | None) -> tuple[str, list[Run]]:
    """A title and the runs to compare: the experiment's, or the children of the sweep's parent run."""
    check_reachable(tracker.uri)
    client = tracker.client
    if sweep is None:
        experiment = client.get_experiment_by_name(tracker.experiment)
        if experiment is None:
            raise ConfigError("tracking.experiment", tracker.experiment, f"an experiment in {tracker.uri}")
        return f"graspexp report: experiment {tracker.experiment}", tracker.search(experiment.experiment_id)
    try:
        parent = client.get_run(sweep)
    except MlflowException as error:
        raise ConfigError("report.sweep", sweep, f"the run id of a sweep's parent run in {tracker.uri}") from error
    children = tracker.search(parent.info.experiment_id, f"tags.mlflow.parentRunId = '{sweep}'")
    return f"graspexp report: sweep {parent.info.run_name}", children


def write_report(tracker: Tracker, sweep: str | None, out_dir: Path) -> Report:
    """Read the runs from MLflow and write `report.md` and `report.png` into `out_dir`."""
    title, runs = _runs(tracker, sweep)
    rows = compared_rows(runs)
    if not rows:
        key, value = ("report.sweep", sweep) if sweep else ("tracking.experiment", tracker.experiment)
        raise ConfigError(key, value, "runs that finished with train, fresh-grasp or declutter metrics")
    left_out = [f"{run.info.run_name} {_which(run)}: {run.info.status}"
                for run in sorted(runs, key=lambda run: run.info.start_time) if run.info.status != "FINISHED"]
    out_dir.mkdir(parents=True, exist_ok=True)
    chart = save_chart(rows, title, out_dir / "report.png")
    markdown = out_dir / "report.md"
    markdown.write_text(render_markdown(title, rows, left_out, chart.name))
    return Report(rows, markdown, chart)


def report_sweep(tracker: Tracker, parent_run_id: str, out_dir: Path) -> Report:
    """Write the sweep's report and log it as artifacts (`report/`) of its parent run, its tables also as the
    parent's description: the run's page in the MLflow UI opens on them."""
    report = write_report(tracker, parent_run_id, out_dir)
    tracker.log_files_to(parent_run_id, report.files, "report")
    tables = "\n".join(line for line in report.markdown.read_text().splitlines() if not line.startswith("!["))
    note = f"{tables}\nThe chart: artifact report/report.png.\n"
    tracker.client.set_tag(parent_run_id, NOTE_TAG, note if len(note) <= MAX_TAG_VAL_LENGTH else
                           f"{note[:MAX_TAG_VAL_LENGTH - 60]}\n\n(cut: the whole report is artifact report/report.md)")
    return report


def sweep_summary(runs: Sequence[Run]) -> dict[str, float]:
    """The sweep at a glance: per HEADLINE metric its mean over the finished jobs (`Headline/...`, beside the jobs'
    own in the chart view) and its max (`Sweep/..._max`); how many jobs there were and how many finished."""
    finished = [run for run in runs if run.info.status == "FINISHED"]
    summary = {"Sweep/jobs": float(len(runs)), "Sweep/jobs_finished": float(len(finished))}
    for name in HEADLINE:
        values = [run.data.metrics[name] for run in finished if not math.isnan(run.data.metrics.get(name, math.nan))]
        if values:
            key = name.replace("/", "_")
            summary.update({f"{HEADLINE_SECTION}/{key}": float(np.mean(values)), f"Sweep/{key}_max": max(values)})
    return summary


def summarise_sweep(tracker: Tracker, parent_run_id: str, runs: Sequence[Run]) -> dict[str, float]:
    """Log `sweep_summary(runs)` to the sweep's parent run: the UI's chart view shows top-level runs, and a
    folded sweep is only its parent there."""
    summary = sweep_summary(runs)
    tracker.log_metrics_to(parent_run_id, summary)
    return summary

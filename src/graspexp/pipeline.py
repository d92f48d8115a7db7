"""The job: compose components from config and run its stages (collect, train, evaluate, audit; or report)."""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property, partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd
from omegaconf import DictConfig

from graspexp.active import ActiveSampling, collect_actively
from graspexp.audit import AuditLevel, audit_dataset
from graspexp.collect import ChunkStore, find_resumable, fingerprint, simulate_grasps, write_dataset
from graspexp.config import dataclass_from, plain, process_count
from graspexp.errors import ConfigError
from graspexp.evaluation import evaluate_model, save_evaluation
from graspexp.features import MODEL_INPUT_COLUMNS, input_columns
from graspexp.inputs import check_trainable, evaluate_settings, load_dataset, train_settings
from graspexp.files import atomic_write
from graspexp.models import load_model, model_features, save_model
from graspexp.plots import save_approach_map, save_confusion_matrix
from graspexp.registry import CLASSIFIERS, FEATURES, OBJECTS
from graspexp.report import report_stage
from graspexp.simulator import COLLECT_STREAM, EVALUATE_STREAM, Perturbations, SceneSpec, Simulator
from graspexp.tracking import Tracker
from graspexp.training import ChoosingModel, labels_for, train_classifier, usable_rows
from graspexp.trial import GraspOutcome, GraspProtocol
from graspexp.validation import validate
from graspexp.world import PhysicsSettings

if TYPE_CHECKING:  # sweep.py imports this module
    from graspexp.sweep import SweepJob

log = logging.getLogger("graspexp")

STAGES = {
    "all": ("collect", "train", "evaluate"),
    "collect": ("collect",),
    "train": ("train",),
    "evaluate": ("evaluate",),
    "audit": ("audit",),
    "report": ("report",),  # alone: reads finished runs from MLflow, see report.py
}


@dataclass
class Job:
    """What the stages of one job share: its config, scene, folder, tracker and results so far."""

    cfg: DictConfig
    spec: SceneSpec
    run_dir: Path
    tracker: Tracker
    metrics: dict[str, float] = field(default_factory=dict)
    dataset: pd.DataFrame | None = None
    model: Any = None

    def log_metrics(self, stage: str, found: dict[str, float]) -> None:
        self.metrics.update(self.tracker.log_metrics(stage, found))

    @property
    def workers(self) -> int:
        """`collect.workers`: a count, or `auto` for the cores this process may use."""
        return process_count(self.cfg.collect.workers)

    @cached_property
    def rest_rpy(self) -> tuple[float, float, float]:
        """The orientation the object rests in: approach maps measure directions from its vertical (read
        once per job: building the object resolves its URDF)."""
        return OBJECTS.build(self.spec.object).rest_rpy

    def chunk_store(self, name: str, stream: int) -> ChunkStore:
        return ChunkStore(self.run_dir / "chunks" / name, fingerprint(self.spec, f"{name}:{stream}"))


def run_name(cfg: DictConfig) -> str:
    return f"{cfg.gripper.name}-{cfg.object.name}-{cfg.sampler.type}-{cfg.classifier.type}"


def run_tags(cfg: DictConfig, sweep: SweepJob | None = None) -> dict[str, str]:
    """The job's choices and stage, and in a sweep its job number and overrides."""
    return {"gripper": cfg.gripper.name, "object": cfg.object.name, "sampler": cfg.sampler.type,
            "classifier": cfg.classifier.type, "stage": cfg.stage, **(sweep.tags() if sweep else {})}


def scene_spec(cfg: DictConfig) -> SceneSpec:
    c = cfg.collect
    return SceneSpec(
        gripper=plain(cfg.gripper),
        object=plain(cfg.object),
        sampler=plain(cfg.sampler),
        physics=dataclass_from(PhysicsSettings, cfg.sim, "sim"),
        protocol=dataclass_from(GraspProtocol, cfg.protocol, "protocol"),
        seed=int(cfg.seed),
        robustness=Perturbations(int(c.perturbations), float(c.perturb_position_std), float(c.perturb_rotation_std)),
    )


def run(cfg: DictConfig, run_dir: Path, sweep: SweepJob | None = None) -> dict[str, float]:
    """Run the stages `cfg.stage` names; returns every stage-prefixed metric (also in metrics.json).

    In a multirun, `sweep` makes the job's MLflow run a child of the sweep's parent run.
    """
    if cfg.stage not in STAGES:
        raise ConfigError("stage", cfg.stage, f"one of {', '.join(STAGES)}")
    validate(cfg, run_dir, STAGES[cfg.stage])  # before anything is simulated, logged or written
    if cfg.stage == "report":
        return report_stage(cfg, run_dir)
    job = Job(cfg, scene_spec(cfg), run_dir, Tracker.from_config(cfg.tracking))
    params = {k: v for k, v in plain(cfg).items() if k != "hydra"}
    with job.tracker.start(run_name(cfg), run_tags(cfg, sweep), params, sweep.parent_run_id if sweep else None):
        for stage in STAGES[cfg.stage]:
            log.info("stage %s", stage)
            STAGE_RUNNERS[stage](job)
            text = json.dumps(job.metrics, indent=2, sort_keys=True)
            atomic_write(run_dir / "metrics.json", lambda tmp: tmp.write_text(text))
        for artifact in ("metrics.json", ".hydra", "run.log"):
            job.tracker.log_artifact(run_dir / artifact, "hydra" if artifact == ".hydra" else None)
    return job.metrics


def collect_stage(job: Job) -> None:
    c = job.cfg.collect
    store = _resumed_store(job, "collect", COLLECT_STREAM)
    simulate = partial(simulate_grasps, job.spec, stream=COLLECT_STREAM, store=store, workers=job.workers,
                       progress=bool(c.progress))
    df = _collect_actively(job, simulate) if c.sampling == "active" else simulate(list(range(int(c.num_grasps))))
    path = write_dataset(df, job.run_dir)
    found = {"grasps": len(df), "success_rate": float(df["success"].mean())}
    found.update({f"outcome_{o.value}": float((df["outcome"] == o.value).mean()) for o in GraspOutcome})
    found["unstable_rate"] = found["outcome_unstable"]
    if job.spec.robustness.count:
        found["robustness_mean"] = float(df["robustness"].mean())
    job.log_metrics("collect", found)
    job.tracker.log_artifact(path, "dataset")
    job.tracker.log_artifact(path.with_suffix(".csv"), "dataset")
    log.info("collected %d grasps, success rate %.3f -> %s", len(df), found["success_rate"], path)
    job.dataset = df


def _collect_actively(job: Job, simulate: Callable[[list[int]], pd.DataFrame]) -> pd.DataFrame:
    """collect.sampling=active: rounds that simulate the candidates the job's classifier is least sure of."""
    cfg, seed = job.cfg, int(job.cfg.seed)
    tunable = CLASSIFIERS.build(cfg.classifier, features=FEATURES.build(cfg.features), seed=seed)
    with Simulator(job.spec) as simulator:  # one scene scores every round's pool
        return collect_actively(dataclass_from(ActiveSampling, cfg.active, "active"), int(cfg.collect.num_grasps),
                                simulate, partial(_expected_poses, simulator, COLLECT_STREAM),
                                ChoosingModel(tunable, train_settings(cfg), seed))


def _expected_poses(simulator: Simulator, stream: int, ids: list[int]) -> pd.DataFrame:
    """The pose columns the trials of `ids` are expected to record, found without simulating them."""
    return pd.DataFrame([simulator.expected_row(stream, i) for i in ids], columns=["grasp_id", *MODEL_INPUT_COLUMNS])


def _resumed_store(job: Job, name: str, stream: int) -> ChunkStore:
    """This job's chunk store for `name`; with `collect.resume`, holding the finished chunks of an earlier
    run with the same scene (the latest under outputs/, or the run directory given), so only the missing
    grasps are simulated. Evaluation's fresh grasps resume the same way: comparing classifiers on one
    dataset then simulates its fresh grasps once."""
    store = job.chunk_store(name, stream)
    resume = job.cfg.collect.resume
    if resume:
        earlier = Path(str(resume)) / "chunks" / name if resume is not True else \
            find_resumable([Path(job.cfg.paths.runs), Path(job.cfg.paths.multirun)], store)
        if earlier is None:
            log.warning("resume: no earlier %s chunks with this config under %s", name, job.cfg.paths.outputs)
        elif earlier.resolve() != store.folder.resolve():
            log.info("resume: %d finished %s chunks taken from %s", store.adopt(earlier), name, earlier)
    return store


def _job_dataset(job: Job, source: Any, key: str) -> pd.DataFrame:
    """The dataset named by `source`, else this job's own (in memory or in its run directory)."""
    if source is not None:
        return load_dataset(source, key)
    return job.dataset if job.dataset is not None else load_dataset(job.run_dir / "dataset.parquet", key)


def train_stage(job: Job) -> None:
    cfg = job.cfg
    dataset = _job_dataset(job, cfg.train.dataset, "train.dataset")
    source = str(cfg.train.dataset or job.run_dir / "dataset.parquet")
    settings = train_settings(cfg)
    check_trainable(dataset, settings, source)
    features = FEATURES.build(cfg.features)
    missing = [column for column in input_columns(features) if column not in dataset.columns]
    if missing:
        raise ConfigError("train.dataset", source, f"a dataset with the columns features={cfg.features.type} reads; "
                          f"missing {missing}", "collect it again, or train with features=pose")
    tunable = CLASSIFIERS.build(cfg.classifier, features=features, seed=int(cfg.seed))
    result = train_classifier(dataset, tunable, settings, int(cfg.seed))
    job.log_metrics("train", result.metrics)
    title = f"{run_name(cfg)}: held-out folds"
    plot = save_confusion_matrix(result.held_out["label"], result.held_out["predicted"], title,
                                 job.run_dir / "confusion_matrix_train.png")
    model_path = save_model(result.model, job.run_dir / "model.skops")
    best = json.dumps(result.best_params, indent=2, default=str)
    atomic_write(job.run_dir / "best_params.json", lambda tmp: tmp.write_text(best))
    approach = save_approach_map(result.held_out, job.rest_rpy, title, job.run_dir / "approach_map_train.png")
    for artifact in (plot, model_path, job.run_dir / "best_params.json", approach):
        job.tracker.log_artifact(artifact)
    job.tracker.log_model(result.model, dataset[model_features(result.model)].head(20))
    log.info("train accuracy %.3f +- %.3f, ROC AUC %.3f +- %.3f, best %s", result.metrics["accuracy_mean"],
             result.metrics["accuracy_std"], result.metrics["roc_auc_mean"], result.metrics["roc_auc_std"],
             result.best_params)
    job.model = result.model


def _model_for_evaluation(job: Job) -> Any:
    source = job.cfg.evaluate.model
    if source is None:
        return job.model if job.model is not None else load_model(job.run_dir / "model.skops")
    return load_model(str(source))


def evaluate_stage(job: Job) -> None:
    model = _model_for_evaluation(job)
    ids = list(range(int(job.cfg.evaluate.num_grasps)))
    fresh = simulate_grasps(job.spec, ids, EVALUATE_STREAM, _resumed_store(job, "evaluate", EVALUATE_STREAM),
                            job.workers, bool(job.cfg.collect.progress))
    fresh = usable_rows(fresh)
    truth = labels_for(fresh, train_settings(job.cfg))
    with Simulator(job.spec) as simulator:
        expected = _expected_poses(simulator, EVALUATE_STREAM, fresh["grasp_id"].tolist())
    evaluation = evaluate_model(model, fresh, truth, expected, evaluate_settings(job.cfg), int(job.cfg.seed))
    path = write_dataset(evaluation.scored, job.run_dir, "evaluation")
    job.log_metrics("eval", evaluation.metrics)
    files = save_evaluation(evaluation, job.rest_rpy, f"{run_name(job.cfg)}: fresh grasps", job.run_dir)
    for artifact in (path, *files):
        job.tracker.log_artifact(artifact)
    found = evaluation.metrics
    log.info("eval accuracy %.3f (majority baseline %.3f), balanced %.3f, ROC AUC %.3f; top %d success %.3f "
             "(all %.3f, lift %.2f)", found["accuracy"], found["majority_baseline"], found["balanced_accuracy"],
             found["roc_auc"], found["top_k"], found["top_k_success"], found["success_rate"], found["top_k_lift"])


def audit_stage(job: Job) -> None:
    a = job.cfg.audit
    dataset = _job_dataset(job, a.dataset, "audit.dataset")
    names = {(str(g), str(o)) for g, o in dataset[["gripper", "object"]].drop_duplicates().itertuples(index=False)}
    if names != {(job.cfg.gripper.name, job.cfg.object.name)}:
        raise ConfigError("audit.dataset", str(a.dataset), f"a dataset of gripper={job.cfg.gripper.name} "
                          f"object={job.cfg.object.name} (it holds {sorted(names)})",
                          "audit with the same config the dataset was collected with")
    levels = [AuditLevel(float(level.position_std), float(level.rotation_std)) for level in a.levels]
    table, found = audit_dataset(job.spec, usable_rows(dataset), int(a.grasps), levels, int(a.perturbations),
                                 job.run_dir / "chunks" / "audit", job.workers, bool(job.cfg.collect.progress))
    path = write_dataset(table, job.run_dir, "audit")
    job.log_metrics("audit", found)
    job.tracker.log_artifact(path)
    log.info("audit of %d grasps: agreement %.3f, identical final poses %.3f, %s", found["grasps"],
             found["agreement"], found["pose_identical"],
             ", ".join(f"{k} {v:.3f}" for k, v in found.items() if k.startswith(("flip_rate", "unstable_rate"))))


STAGE_RUNNERS: dict[str, Callable[[Job], None]] = {
    "collect": collect_stage,
    "train": train_stage,
    "evaluate": evaluate_stage,
    "audit": audit_stage,
}

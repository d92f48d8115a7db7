"""The job: compose components from config and run the collect, train and evaluate stages."""

from __future__ import annotations

import json
import math
import logging
from pathlib import Path
from typing import Any

import mlflow.sklearn
import pandas as pd
from omegaconf import DictConfig

from graspexp.collect import simulate_grasps, write_dataset
from graspexp.config import dataclass_from, plain
from graspexp.errors import ConfigError
from graspexp.evaluation import score_fresh_grasps
from graspexp.models import load_model, save_model
from graspexp.plots import save_confusion_matrix
from graspexp.registry import CLASSIFIERS
from graspexp.simulator import COLLECT_STREAM, EVALUATE_STREAM, POSE_COLUMNS, SceneSpec
from graspexp.tracking import Tracker
from graspexp.training import TrainSettings, train_classifier
from graspexp.trial import GraspOutcome, GraspProtocol
from graspexp.world import PhysicsSettings

log = logging.getLogger("graspexp")

STAGES = {"all": ("collect", "train", "evaluate"), "collect": ("collect",), "train": ("train",), "evaluate": ("evaluate",)}
REQUIRED_COLUMNS = [*POSE_COLUMNS, "grasp_id", "success"]


def run_name(cfg: DictConfig) -> str:
    return f"{cfg.gripper.name}-{cfg.object.name}-{cfg.sampler.type}-{cfg.classifier.type}"


def scene_spec(cfg: DictConfig) -> SceneSpec:
    return SceneSpec(
        gripper=plain(cfg.gripper),
        object=plain(cfg.object),
        sampler=plain(cfg.sampler),
        physics=dataclass_from(PhysicsSettings, cfg.sim, "sim"),
        protocol=dataclass_from(GraspProtocol, cfg.protocol, "protocol"),
        seed=int(cfg.seed),
    )


def run(cfg: DictConfig, run_dir: Path) -> dict[str, float]:
    """Run the stages `cfg.stage` names; returns every stage-prefixed metric (also in metrics.json)."""
    if cfg.stage not in STAGES:
        raise ConfigError("stage", cfg.stage, f"one of {', '.join(STAGES)}")
    run_dir.mkdir(parents=True, exist_ok=True)
    spec = scene_spec(cfg)
    t = cfg.tracking
    tracker = Tracker(t.uri, t.experiment, t.get("artifact_root"), enabled=bool(t.enabled))
    tags = {"gripper": cfg.gripper.name, "object": cfg.object.name, "sampler": cfg.sampler.type,
            "classifier": cfg.classifier.type, "stage": cfg.stage}
    params = {k: v for k, v in plain(cfg).items() if k != "hydra"}
    metrics: dict[str, float] = {}
    with tracker.start(run_name(cfg), tags, params):
        dataset, model = None, None
        for stage in STAGES[cfg.stage]:
            log.info("stage %s", stage)
            if stage == "collect":
                dataset = collect_stage(cfg, spec, run_dir, tracker, metrics)
            elif stage == "train":
                model = train_stage(cfg, run_dir, tracker, metrics, dataset)
            else:
                evaluate_stage(cfg, spec, run_dir, tracker, metrics, model)
            (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True))
        tracker.log_artifact(run_dir / "metrics.json")
        tracker.log_artifact(run_dir / ".hydra", "hydra")
        tracker.log_artifact(run_dir / "run.log")
    return metrics


def collect_stage(cfg: DictConfig, spec: SceneSpec, run_dir: Path, tracker: Tracker, metrics: dict) -> pd.DataFrame:
    c = cfg.collect
    df = simulate_grasps(spec, list(range(int(c.num_grasps))), COLLECT_STREAM, int(c.workers), bool(c.progress))
    path = write_dataset(df, run_dir)
    found = {"grasps": len(df), "success_rate": float(df["success"].mean())}
    found.update({f"outcome_{o.value}": float((df["outcome"] == o.value).mean()) for o in GraspOutcome})
    metrics.update(tracker.log_metrics("collect", found))
    tracker.log_artifact(path, "dataset")
    tracker.log_artifact(path.with_suffix(".csv"), "dataset")
    log.info("collected %d grasps, success rate %.3f -> %s", len(df), found["success_rate"], path)
    return df


def load_dataset(path: str | Path) -> pd.DataFrame:
    path = Path(path)
    if not path.is_file():
        raise ConfigError("train.dataset", str(path), "an existing dataset.parquet or dataset.csv file")
    df = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    missing = [col for col in REQUIRED_COLUMNS if col not in df.columns]
    if missing:
        raise ConfigError("train.dataset", str(path), f"a dataset with the columns {REQUIRED_COLUMNS}; missing {missing}")
    return df


def check_trainable(dataset: pd.DataFrame, settings: TrainSettings, source: str) -> None:
    """Both labels, and enough of the rarer one for every split and fold to see it."""
    counts = dataset["success"].astype(bool).value_counts()
    needed = math.ceil(settings.cv_folds / (1.0 - settings.test_size)) + 1
    rarest = int(counts.min()) if len(counts) == 2 else 0
    if rarest < needed:
        found = ", ".join(f"{int(n)} {'successes' if label else 'failures'}" for label, n in counts.items())
        raise ConfigError("train.dataset", f"{source} ({found})",
                          f"at least {needed} grasps of each label for train.cv_folds={settings.cv_folds}",
                          "collect more grasps (collect.num_grasps) or change the sampler so both outcomes occur")


def train_stage(cfg: DictConfig, run_dir: Path, tracker: Tracker, metrics: dict, dataset: pd.DataFrame | None) -> Any:
    tc = cfg.train
    if tc.dataset is not None:
        dataset = load_dataset(tc.dataset)
    elif dataset is None:
        dataset = load_dataset(run_dir / "dataset.parquet")
    settings = dataclass_from(TrainSettings, {k: v for k, v in plain(tc).items() if k != "dataset"}, "train")
    check_trainable(dataset, settings, str(tc.dataset or run_dir / "dataset.parquet"))
    tunable = CLASSIFIERS.build(cfg.classifier, features=list(POSE_COLUMNS), seed=int(cfg.seed))
    result = train_classifier(dataset, tunable, settings, int(cfg.seed))
    metrics.update(tracker.log_metrics("train", result.metrics))
    plot = save_confusion_matrix(result.test_labels, result.test_predictions,
                                 f"{run_name(cfg)}: train splits", run_dir / "confusion_matrix_train.png")
    model_path = save_model(result.model, run_dir / "model.skops")
    (run_dir / "best_params.json").write_text(json.dumps(result.best_params, indent=2, default=str))
    for artifact in (plot, model_path, run_dir / "best_params.json"):
        tracker.log_artifact(artifact)
    tracker.log_model(result.model, dataset[POSE_COLUMNS].head(20))
    log.info("train accuracy %.3f +- %.3f, best %s", result.metrics["accuracy_mean"], result.metrics["accuracy_std"],
             result.best_params)
    return result.model


def _model_for_evaluation(cfg: DictConfig, run_dir: Path, model: Any) -> Any:
    source = cfg.evaluate.model
    if source is None:
        return model if model is not None else load_model(run_dir / "model.skops")
    source = str(source)
    if source.startswith(("runs:/", "models:/", "mlflow-artifacts:/")):
        return mlflow.sklearn.load_model(source)
    return load_model(source)


def evaluate_stage(cfg: DictConfig, spec: SceneSpec, run_dir: Path, tracker: Tracker, metrics: dict, model: Any) -> None:
    model = _model_for_evaluation(cfg, run_dir, model)
    e = cfg.evaluate
    fresh = simulate_grasps(spec, list(range(int(e.num_grasps))), EVALUATE_STREAM, int(cfg.collect.workers),
                            bool(cfg.collect.progress))
    scored, found = score_fresh_grasps(model, fresh)
    path = write_dataset(scored, run_dir, "evaluation")
    metrics.update(tracker.log_metrics("eval", found))
    plot = save_confusion_matrix(scored["success"], scored["predicted"], f"{run_name(cfg)}: fresh grasps",
                                 run_dir / "confusion_matrix_eval.png")
    for artifact in (path, plot):
        tracker.log_artifact(artifact)
    log.info("eval accuracy %.3f (majority baseline %.3f), balanced %.3f, ROC AUC %.3f", found["accuracy"],
             found["majority_baseline"], found["balanced_accuracy"], found["roc_auc"])

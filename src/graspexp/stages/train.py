"""The train stage: the held-out estimate of the job's classifier on a dataset, then the final model."""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Annotated, Any

import pandas as pd

from graspexp.core.errors import ConfigError
from graspexp.core.files import atomic_write
from graspexp.core.settings import Spec, declared_fields
from graspexp.dataset import POSE_COLUMNS, dataset_scene, load_dataset
from graspexp.learn.classifiers import check_classifier
from graspexp.learn.features import input_columns
from graspexp.learn.geometry import surface_step
from graspexp.learn.models import model_features, save_model, with_scene
from graspexp.learn.plots import save_approach_map, save_confusion_matrix
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.learn.training import (
    TrainResult,
    TrainSettings,
    check_planned,
    check_trainable,
    out_of_bag,
    train_classifier,
)
from graspexp.stages.job import Job
from graspexp.stages.pictures import of_scene, save_grasp_views_of
from graspexp.stages.scene import Scene
from graspexp.stages.stage import STAGES, Input, Source, Stage
from graspexp.stages.surfaces import check_source, described

BASELINE_FILE = "baseline.skops"  # a geometry model's pose-only baseline, beside model.skops
POSE_FEATURES = ("pose", "rotation")  # the feature sets that read only the grasp's pose: a geometry model's baseline

log = logging.getLogger("graspexp")


@dataclass(frozen=True)
class TrainStageSettings(TrainSettings):
    """The training scheme, and the dataset the train stage reads."""

    dataset: Annotated[str | None, Spec("a dataset.parquet or .csv; null: this run's own. Its scene (the gripper, "
                                        "object, sampler, protocol and sim it was collected with) is the job's, "
                                        "unless the command line sets them",
                                        allowed="a dataset file path, or null")] = None
    baseline: Annotated[str | None, Spec("features=geometry: also train this pose-only feature set on the same rows "
                                         "and folds, the baseline evaluation reports beside it (null: none)",
                                         choices=(*POSE_FEATURES, None))] = "rotation"




def train(job: Job) -> None:
    s = job.settings
    dataset = job.dataset_from(s.train.dataset, KEY)
    source = str(s.train.dataset or job.run_dir / "dataset.parquet")
    check_trainable(dataset, s.train, source)
    single = len(job.scene.library) == 1  # one object, one rest for features and maps (a set's rest each their own way)
    features = job.scene.features
    dataset = described(dataset, features, Path(source).parent, "train.dataset", leave_out_thin=True)
    missing = [column for column in input_columns(features) if column not in dataset.columns]
    if missing:
        raise ConfigError("train.dataset", source, f"a dataset with the columns features={s.features['type']} reads; "
                          f"missing {missing}", "collect it again, or train with features=pose")
    result = _trained(job, dataset, features, "train")
    if surface_step(features) is not None and s.train.baseline is not None:  # what the pose alone predicts
        job.baseline = _trained(job, dataset, FEATURES.build({"type": s.train.baseline}), "train_baseline").model
        job.log_artifacts(save_model(job.baseline, job.run_dir / BASELINE_FILE))
    title = f"{job.name}: held-out folds"
    plot = save_confusion_matrix(result.held_out["label"], result.held_out["predicted"], title,
                                 job.run_dir / "confusion_matrix_train.png")
    model_path = save_model(result.model, job.run_dir / "model.skops")
    best = json.dumps(result.best_params, indent=2, default=str)
    best_path = atomic_write(job.run_dir / "best_params.json", lambda tmp: tmp.write_text(best))
    job.log_artifacts(plot, model_path, best_path)
    if single:
        job.log_artifacts(save_approach_map(result.held_out, job.rest_rpy, title,
                                            job.run_dir / "approach_map_train.png"))
    if s.render.enabled and single and of_scene(dataset, job.scene.names):
        started = time.perf_counter()
        with job.scene.simulator() as simulator:
            job.log_artifacts(save_grasp_views_of(simulator, result.held_out, s.render, title,
                                                  job.run_dir / "grasps_3d_train.png"))
        log.info("pictures of the training grasps in %.1f s", time.perf_counter() - started)
    elif s.render.enabled and single:
        log.warning("no grasps_3d_train.png: the dataset's grasps were collected with another gripper or object")
    job.tracker.log_model(result.model, dataset[model_features(result.model)].head(20))
    log.info("train accuracy %.3f +- %.3f, ROC AUC %.3f +- %.3f, best %s", result.metrics["accuracy_mean"],
             result.metrics["accuracy_std"], result.metrics["roc_auc_mean"], result.metrics["roc_auc_std"],
             result.best_params)
    job.model = result.model


def _trained(job: Job, dataset: pd.DataFrame, features: Any, stage: str) -> TrainResult:
    """The job's classifier on `features`, its held-out figures logged under `stage`, carrying the scene its rows
    were collected in (that of train.dataset)."""
    s = job.settings
    scheme = s.train
    if job.ahead and scheme.n_jobs == "auto":  # the fresh grasps' workers have their cores: fit on those left
        scheme = replace(scheme, n_jobs=max(1, scheme.processes - job.executor.workers))
    result = train_classifier(dataset, CLASSIFIERS.build(s.classifier, features=features, seed=s.seed), scheme, s.seed)
    objects = sorted(dataset["object"].astype(str).unique()) if "object" in dataset else None
    with_scene(result.model, job.scene.record, objects)
    job.log_metrics(stage, result.metrics)
    return result


def check(scene: Scene, run_dir: Path, stages: Sequence[str]) -> None:
    """scikit-learn judges the classifier's values; train.tuning=oob needs a classifier that bags; a dataset given
    can be trained on, and so can the one the job will collect, as far as its objects and grasps tell before the
    first grasp (folds split by object, a label's fewest grasps); a feature set that reads the object's rest needs
    one object."""
    s = scene.settings
    check_classifier(s.classifier, s.seed)
    bagged = out_of_bag(CLASSIFIERS.build(s.classifier, features=list(POSE_COLUMNS), seed=s.seed), s.train)
    inner_folds = not bagged or s.train.decision_threshold == "tuned"
    if s.train.dataset is not None:
        dataset = load_dataset(s.train.dataset, KEY)
        check_trainable(dataset, s.train, str(s.train.dataset))
        objects = int(dataset["object"].nunique()) if "object" in dataset else 1
        check_planned(objects, len(dataset), s.train, inner_folds)
    elif "collect" in stages:  # the objects (or tables) it will collect on, prepared by now, and grasps on each
        objects = s.collect.tables or len(scene.members)
        check_planned(objects, objects * s.collect.num_grasps, s.train, inner_folds)
    check_source(scene, scene.features, "features.source",
                 folder=None if s.train.dataset is None else Path(s.train.dataset).parent)
    if len(scene.library) > 1 and "rest_rpy" in declared_fields(FEATURES.get(s.features["type"])):
        raise ConfigError("features", s.features["type"], "a feature set that reads no object's rest for an object "
                          "set (pose or rotation): its members rest each their own way")


KEY = "train.dataset"
DATASET = Input(KEY, "dataset.parquet", partial(load_dataset, key=KEY), "a dataset")
STAGE = STAGES.register("train")(Stage(
    "train", "nested cross-validation, then the final model on all usable rows", train,
    sections={"train": TrainStageSettings}, reads=(DATASET,),
    writes=("model.skops", BASELINE_FILE, "best_params.json", "confusion_matrix_train.png", "approach_map_train.png",
            "grasps_3d_train.png"),
    check=check, source=Source(DATASET, partial(dataset_scene, key=KEY))))

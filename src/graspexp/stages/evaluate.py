"""The evaluate stage: score the model on fresh simulated grasps it never saw, and plan with it."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Annotated, Any

import pandas as pd

from graspexp.core.background import Background
from graspexp.core.errors import ConfigError
from graspexp.core.files import atomic_write
from graspexp.core.settings import Spec
from graspexp.dataset import check_finite, usable_rows, write_dataset
from graspexp.execution.chunks import ChunkStore
from graspexp.learn.evaluation import EvaluateSettings, evaluate_model, learning_curve, per_object, save_evaluation
from graspexp.learn.geometry import SOURCES
from graspexp.learn.models import generalises, is_model_uri, load_model, model_objects, model_scene
from graspexp.learn.plots import save_learning_curve
from graspexp.learn.training import labels_for, training_rows
from graspexp.sim.simulator import EVALUATE_STREAM
from graspexp.stages.job import Job, expected_poses
from graspexp.stages.pictures import save_first_ranked, save_grasp_snapshots, save_grasp_views_of
from graspexp.stages.scene import Scene, check_carried
from graspexp.stages.stage import STAGES, Input, Source, Stage
from graspexp.stages.surfaces import check_source, described, without_surface_columns, write_clouds
from graspexp.stages.train import BASELINE_FILE

log = logging.getLogger("graspexp")


@dataclass(frozen=True)
class EvaluateStageSettings(EvaluateSettings):
    """The planning figures, and what the evaluate stage scores: the fresh grasps and the model."""

    num_grasps: Annotated[int, Spec("fresh grasps, from a seed stream collection never uses", ge=1)] = 100
    model: Annotated[str | None, Spec("a model.skops or an MLflow models:/ or runs:/ URI; null: this run's. Its "
                                      "scene (what its training grasps were collected with) is the job's, unless "
                                      "the command line sets it",
                                      allowed="a model file path or MLflow model URI, or null")] = None
    other_scene: Annotated[bool, Spec("evaluate evaluate.model on purpose in a scene the command line sets that "
                                      "differs from the model's own, e.g. a new object (false: an error naming both)"
                                      )] = False
    objects: Annotated[dict[str, Any] | None, Spec("an object set's keys that evaluation changes, so one command "
                                                   "trains on some objects and evaluates on others, e.g. {split: "
                                                   "test}; they may share none (null: evaluate on the job's objects)",
                                                   allowed="a mapping of the object set's keys it changes, e.g. "
                                                           "{split: test, limit: 20}, or null")] = None
    source: Annotated[str | None, Spec("the cloud a geometry model's features read of the evaluated objects: "
                                       "surface, view (needs a camera) or null, the one it was trained on; e.g. a "
                                       "model trained on surfaces scored from the camera's view",
                                       choices=(None, *SOURCES))] = None
    learning_curve: Annotated[tuple[int, ...], Spec("object sets: refit the model on the first n training objects "
                                                    "(seeded order) for each n, scored on the evaluation objects "
                                                    "(learning_curve.png); empty: none",
                                                    allowed="a list of object counts >= 1")] = ()




def _model(job: Job) -> Any:
    source = job.settings.evaluate.model
    if source is None:
        return job.model if job.model is not None else load_model(job.run_dir / "model.skops")
    model = load_model(source)
    if is_model_uri(source):
        check_carried(STAGE.source, model_scene(model), job.settings, trained_on(model))
    return model


def trained_on(model: Any) -> list[str] | None:
    """The objects a model was trained on, if it may be evaluated on others ([] where it does not say), else None."""
    return (model_objects(model) or []) if generalises(model) else None


def _baseline(job: Job) -> Any:
    """A geometry model's pose-only baseline: trained in this job, else the file beside the model's (None: none)."""
    if job.baseline is not None:
        return job.baseline
    source = job.settings.evaluate.model
    folder = job.run_dir if source is None else None if is_model_uri(source) else Path(source).parent
    path = None if folder is None else folder / BASELINE_FILE
    return load_model(path) if path is not None and path.is_file() else None


def _simulated(job: Job, members: list[tuple[Scene, ChunkStore]],
               stop: threading.Event | None = None) -> list[tuple[Scene, pd.DataFrame]]:
    """Each object with the usable rows of its evaluate.num_grasps fresh grasps, from its store. Finished chunks are
    reused (from collect.resume or this run directory): a NaN in one would be scored silently, so it is an error."""
    s = job.settings
    frames = job.simulated(members, EVALUATE_STREAM, list(range(s.evaluate.num_grasps)), stop)
    simulated = []
    for (member, store), rows in zip(members, frames):
        check_finite(rows, "collect.resume" if s.collect.resume else "hydra.run.dir", str(store.folder))
        simulated.append((member, usable_rows(rows)))
    return simulated


def simulate_ahead(job: Job) -> Background[list[tuple[Scene, pd.DataFrame]]] | None:
    """The fresh grasps, simulated by the executor's worker processes while this process trains the model (or, in
    stage=evaluate, opens the job's MLflow run): training keeps one core busy, the others would sit idle. Not when
    the trials would run in this process, nor when every fresh grasp is already done (collect.resume). They are the
    same grasps either way: each is drawn from (seed, stream, grasp id)."""
    if not job.executor.beside:
        return None
    members = job.member_stores(NAME, EVALUATE_STREAM, job.scene.evaluated)
    wanted = set(range(job.settings.evaluate.num_grasps))
    if all(wanted <= store.done_ids() for _, store in members):
        return None
    log.info("the fresh grasps for evaluation are simulated while %s",
             "the job's MLflow run opens" if job.settings.stage == NAME else "the model trains")
    return job.in_background(partial(_simulated, job, members), "fresh grasps")


def _fresh(job: Job, scene: Scene) -> list[tuple[Scene, pd.DataFrame]]:
    """The fresh grasps simulated ahead (simulate_ahead), else now."""
    return job.ahead_or(NAME, lambda: _simulated(job, job.member_stores(NAME, EVALUATE_STREAM, scene)),
                        waiting="the fresh grasps simulated ahead")


def evaluate(job: Job) -> None:
    s = job.settings
    model = _model(job)
    check_source(job.scene, model, KEY, s.evaluate.source)  # a model reached only now (an MLflow URI)
    scene = job.scene.evaluated
    trained, evaluated = set(model_objects(model) or []), {member.object.name for member in scene.members}
    if trained and not trained & evaluated:  # said once, with the objects the model and the evaluation really have
        log.info("a model of %d objects evaluated on %d objects it has not seen", len(trained), len(evaluated))
    if len(scene.library) > 1:
        evaluate_set(job, scene, model)
        return
    [(_, fresh)] = _fresh(job, scene)
    truth = labels_for(fresh, s.train)
    clouds = write_clouds(scene.members, job.run_dir)
    with scene.simulator() as simulator:
        expected = expected_poses(simulator, EVALUATE_STREAM, fresh["grasp_id"].tolist()).assign(
            object=fresh["object"].to_numpy())
        evaluation = evaluate_model(model, described(fresh, model, clouds, KEY, s.evaluate.source), truth,
                                    described(expected, model, clouds, KEY, s.evaluate.source), s.evaluate, s.seed)
        path = write_dataset(without_surface_columns(evaluation.scored), job.run_dir, "evaluation", scene=job.scene.record)
        job.log_metrics("eval", evaluation.metrics)
        title = f"{job.name}: fresh grasps"
        files = save_evaluation(evaluation, job.rest_rpy, title, job.run_dir)
        job.log_artifacts(path, *files)
        _baseline_figures(job, fresh, expected, truth)
        if s.render.enabled:  # after the collection, in this process: the workers never render
            started = time.perf_counter()
            job.log_artifacts(save_grasp_views_of(simulator, evaluation.scored, s.render, title,
                                                  job.run_dir / "grasps_3d_eval.png"))
            snapshots = job.run_dir / "grasps_eval.png"
            try:
                save_grasp_snapshots(simulator, evaluation.scored, EVALUATE_STREAM, s.render, title, snapshots)
            finally:  # a grasp that did not reproduce is shown in it
                job.log_artifacts(snapshots)
            log.info("pictures of the fresh grasps in %.1f s", time.perf_counter() - started)
    found = evaluation.metrics
    log.info("eval accuracy %.3f (majority baseline %.3f), balanced %.3f, ROC AUC %.3f; top %d success %.3f "
             "(all %.3f, lift %.2f)", found["accuracy"], found["majority_baseline"], found["balanced_accuracy"],
             found["roc_auc"], found["top_k"], found["top_k_success"], found["success_rate"], found["top_k_lift"])


def _baseline_figures(job: Job, fresh: pd.DataFrame, expected: pd.DataFrame, truth: pd.Series,
                      per_objects: bool = False) -> dict[str, float] | None:
    """The pose-only baseline's figures on the same fresh grasps, logged as eval_baseline/* (None: no baseline)."""
    baseline = _baseline(job)
    if baseline is None:
        return None
    s = job.settings
    evaluation = evaluate_model(baseline, fresh, truth, expected, s.evaluate, s.seed)
    if per_objects:
        evaluation.metrics.update(per_object(evaluation.scored, s.evaluate.top_k)[0])
    job.log_metrics("eval_baseline", evaluation.metrics)
    return evaluation.metrics


def evaluate_set(job: Job, scene: Scene, model: Any) -> None:
    """A set of objects (new to the model, in a novel-object study): evaluate.num_grasps fresh candidates per
    object, all simulated, scored and ranked; the pooled figures, and planning per object (objects.csv), beside
    a geometry model's pose-only baseline."""
    s = job.settings
    clouds = write_clouds(scene.members, job.run_dir)
    fresh, expected = [], []
    for member, rows in _fresh(job, scene):
        with member.simulator() as simulator:
            expected.append(expected_poses(simulator, EVALUATE_STREAM, rows["grasp_id"].tolist()).assign(
                object=rows["object"].to_numpy()))
        fresh.append(rows)
    fresh_rows, expected_rows = pd.concat(fresh, ignore_index=True), pd.concat(expected, ignore_index=True)
    truth = labels_for(fresh_rows, s.train)
    fresh_rows, expected_rows = (described(rows, model, clouds, KEY, s.evaluate.source)
                                 for rows in (fresh_rows, expected_rows))
    evaluation = evaluate_model(model, fresh_rows, truth, expected_rows, s.evaluate, s.seed)
    found, table = per_object(evaluation.scored, s.evaluate.top_k)
    evaluation.metrics.update(found)
    path = write_dataset(without_surface_columns(evaluation.scored), job.run_dir, "evaluation", scene=scene.record)
    objects = atomic_write(job.run_dir / "objects.csv", lambda tmp: table.to_csv(tmp, index=False))
    job.log_metrics("eval", evaluation.metrics)
    title = f"{job.name}: fresh grasps"
    job.log_artifacts(path, objects, *save_evaluation(evaluation, None, title, job.run_dir))
    baseline = _baseline_figures(job, fresh_rows, expected_rows, truth, per_objects=True)
    if s.evaluate.learning_curve:
        job.log_artifacts(*_learning_curve(job, model, fresh_rows, expected_rows, truth))
    if s.render.enabled:
        job.log_artifacts(save_first_ranked(scene.members, evaluation.scored, EVALUATE_STREAM, s.render, title,
                                            job.run_dir / "grasps_eval.png"))
    log.info("eval on %d objects: ROC AUC %.3f, balanced accuracy %.3f; top-1 success %.3f (random pick %.3f, "
             "oracle %.3f, top-1 of the oracle's objects %.3f)", found["objects"], evaluation.metrics["roc_auc"],
             evaluation.metrics["balanced_accuracy"], found["top_1_success"], found["base_rate"], found["oracle"],
             found["top_1_success_of_oracle"])
    if baseline is not None:
        log.info("pose-only baseline: ROC AUC %.3f, top-1 success %.3f, of the oracle's objects %.3f",
                 baseline["roc_auc"], baseline["top_1_success"], baseline["top_1_success_of_oracle"])


def _learning_curve(job: Job, model: Any, fresh: pd.DataFrame, expected: pd.DataFrame, truth: pd.Series) -> list[Path]:
    """The model and its baseline refit on the first n training objects for each n of evaluate.learning_curve,
    scored on these fresh grasps: learning_curve.csv and .png."""
    s = job.settings
    source = s.train.dataset or job.run_dir / "dataset.parquet"
    rows = usable_rows(job.dataset_from(s.train.dataset, "train.dataset"))
    rows = described(rows, model, Path(source).parent, "train.dataset", leave_out_thin=True)
    baseline = _baseline(job)
    models = {f"features={s.features['type']}": model,
              **({f"pose-only baseline (features={s.train.baseline})": baseline} if baseline is not None else {})}
    curve = learning_curve(models, rows, labels_for(rows, s.train), fresh, expected, truth, s.evaluate.learning_curve,
                           s.evaluate.top_k, s.seed, partial(training_rows, settings=s.train, seed=s.seed))
    table = atomic_write(job.run_dir / "learning_curve.csv", lambda tmp: curve.to_csv(tmp, index=False))
    return [table, save_learning_curve(curve, f"{job.name}: learning curve", job.run_dir / "learning_curve.png")]


def check(scene: Scene, run_dir: Path, stages: Sequence[str]) -> None:
    """The learning curve's object counts; the objects evaluate.objects makes (another set, none of the job's);
    labels of robustness need the nudges that score the fresh grasps."""
    s = scene.settings
    if any(count < 1 for count in s.evaluate.learning_curve):
        raise ConfigError("evaluate.learning_curve", list(s.evaluate.learning_curve),
                          "a list of training object counts, each at least 1")
    if s.evaluate.objects is not None and len(scene.library) < 2:
        raise ConfigError("evaluate.objects", s.evaluate.objects, "null for a single object; with an object set, "
                          "the keys evaluation changes, e.g. {split: test}")
    if s.train.target == "robust" and s.collect.perturbations == 0:
        raise ConfigError("train.target", "robust", "grasps with robustness scores",
                          "collect them with collect.perturbations=K (K > 0)")
    model = s.evaluate.model
    if model is not None and Path(model).is_file():
        check_source(scene, load_model(model), KEY, s.evaluate.source)
    else:
        check_source(scene, scene.features, "features.source", s.evaluate.source)


KEY = "evaluate.model"
NAME = "evaluate"
MODEL = Input(KEY, "model.skops", load_model, "a model", loaded_later=is_model_uri, example=" or models:/<model id>")
STAGE = STAGES.register(NAME)(Stage(
    NAME, "evaluate.num_grasps fresh grasps, classified and compared with their simulated labels; planning figures",
    evaluate, sections={NAME: EvaluateStageSettings}, reads=(MODEL,),
    writes=("evaluation.parquet", "evaluation.csv", "objects.csv", "learning_curve.csv", "feature_importance.csv",
            "confusion_matrix_eval.png", "roc_curve_eval.png", "calibration_eval.png", "approach_map_eval.png",
            "feature_importance_eval.png", "grasps_eval.png", "grasps_3d_eval.png", "learning_curve.png",
            f"chunks/{NAME}/"),
    check=check, source=Source(MODEL, lambda value: model_scene(load_model(value)), allowed="evaluate.other_scene",
                               novel=lambda value: trained_on(load_model(value))),
    simulates=lambda scene: scene.evaluated, ahead=simulate_ahead))

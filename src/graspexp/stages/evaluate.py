"""The evaluate stage: score the model on fresh simulated grasps it never saw, and plan with it."""

from __future__ import annotations

import logging
import time
from functools import partial
from typing import Any

import pandas as pd

from graspexp.core.files import atomic_write
from graspexp.dataset import check_finite, usable_rows, write_dataset
from graspexp.learn.evaluation import evaluate_model, per_object, save_evaluation
from graspexp.learn.models import is_model_uri, load_model
from graspexp.learn.training import labels_for
from graspexp.sim.collection import Part, run_parts, simulate_grasps
from graspexp.sim.simulator import EVALUATE_STREAM, Simulator
from graspexp.sim.worker import collect_task
from graspexp.stages.job import Job, Stage, expected_poses
from graspexp.stages.pictures import save_grasp_snapshots, save_grasp_views_of
from graspexp.stages.scene import check_model_scene

log = logging.getLogger("graspexp")


def _model(job: Job) -> Any:
    source = job.settings.evaluate.model
    if source is None:
        return job.model if job.model is not None else load_model(job.run_dir / "model.skops")
    model = load_model(source)
    if is_model_uri(source):
        check_model_scene(model, job.settings)
    return model


def evaluate(job: Job) -> None:
    s = job.settings
    model = _model(job)
    if job.scene.is_set:
        evaluate_set(job, model)
        return
    ids = list(range(s.evaluate.num_grasps))
    store = job.resumed_store("evaluate", EVALUATE_STREAM)
    fresh = simulate_grasps(job.spec, ids, EVALUATE_STREAM, store, job.executor, s.collect.progress)
    # Finished chunks are reused (from collect.resume or this run directory): a NaN in one would be scored silently.
    check_finite(fresh, "collect.resume" if s.collect.resume else "hydra.run.dir", str(store.folder))
    fresh = usable_rows(fresh)
    truth = labels_for(fresh, s.train)
    with Simulator(job.spec) as simulator:
        expected = expected_poses(simulator, EVALUATE_STREAM, fresh["grasp_id"].tolist())
        evaluation = evaluate_model(model, fresh, truth, expected, s.evaluate, s.seed)
        path = write_dataset(evaluation.scored, job.run_dir, "evaluation", scene=job.scene.record)
        job.log_metrics("eval", evaluation.metrics)
        title = f"{job.name}: fresh grasps"
        files = save_evaluation(evaluation, job.rest_rpy, title, job.run_dir)
        job.log_artifacts(path, *files)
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


def evaluate_set(job: Job, model: Any) -> None:
    """A set of objects (new to the model, in a novel-object study): evaluate.num_grasps fresh candidates per
    object, all simulated, scored and ranked; the pooled figures, and planning per object (objects.csv)."""
    s = job.settings
    ids = list(range(s.evaluate.num_grasps))
    members = job.member_stores("evaluate", EVALUATE_STREAM)
    frames = run_parts([Part(member.spec, ids, store) for member, store in members],
                       partial(collect_task, stream=EVALUATE_STREAM), job.executor, s.collect.progress)
    fresh, expected = [], []
    for (member, store), rows in zip(members, frames):
        check_finite(rows, "collect.resume" if s.collect.resume else "hydra.run.dir", str(store.folder))
        rows = usable_rows(rows)
        with Simulator(member.spec) as simulator:
            expected.append(expected_poses(simulator, EVALUATE_STREAM, rows["grasp_id"].tolist()))
        fresh.append(rows)
    fresh_rows = pd.concat(fresh, ignore_index=True)
    evaluation = evaluate_model(model, fresh_rows, labels_for(fresh_rows, s.train),
                                pd.concat(expected, ignore_index=True), s.evaluate, s.seed)
    found, table = per_object(evaluation.scored, s.evaluate.top_k)
    evaluation.metrics.update(found)
    path = write_dataset(evaluation.scored, job.run_dir, "evaluation", scene=job.scene.record)
    objects = atomic_write(job.run_dir / "objects.csv", lambda tmp: table.to_csv(tmp, index=False))
    job.log_metrics("eval", evaluation.metrics)
    job.log_artifacts(path, objects, *save_evaluation(evaluation, None, f"{job.name}: fresh grasps", job.run_dir))
    log.info("eval on %d objects: ROC AUC %.3f, balanced accuracy %.3f; top-1 success %.3f (random pick %.3f, "
             "oracle %.3f, top-1 of the oracle's objects %.3f)", found["objects"], evaluation.metrics["roc_auc"],
             evaluation.metrics["balanced_accuracy"], found["top_1_success"], found["base_rate"], found["oracle"],
             found["top_1_success_of_oracle"])


STAGE = Stage("evaluate", evaluate)

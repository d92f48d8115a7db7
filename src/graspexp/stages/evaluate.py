"""The evaluate stage: score the model on fresh simulated grasps it never saw, and plan with it."""

from __future__ import annotations

import logging
import time
from typing import Any

from graspexp.dataset import check_finite, usable_rows, write_dataset
from graspexp.learn.evaluation import evaluate_model, save_evaluation
from graspexp.learn.models import is_model_uri, load_model
from graspexp.learn.training import labels_for
from graspexp.sim.collection import simulate_grasps
from graspexp.sim.simulator import EVALUATE_STREAM, Simulator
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
    ids = list(range(s.evaluate.num_grasps))
    store = job.resumed_store("evaluate", EVALUATE_STREAM)
    fresh = simulate_grasps(job.spec, ids, EVALUATE_STREAM, store, s.collect.pool)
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


STAGE = Stage("evaluate", evaluate)

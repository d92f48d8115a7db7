"""What the settings' types and bounds cannot say, checked before anything is simulated, logged or written.

A typo can otherwise surface hours into a collection, or never. Settings.from_config has checked every
key's type and bounds; here the components are built as the stages will build them (their URDFs parsed,
scikit-learn judging the classifier's values), the run directory is tried, the dataset and model files
the stages will read are loaded and checked, a tracking server is asked whether it answers, and the rules that
tie sections together are applied.
Every failure is one ConfigError.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

from graspexp.core.errors import ConfigError
from graspexp.core.settings import declared_fields
from graspexp.dataset import POSE_COLUMNS, load_dataset
from graspexp.learn.classifiers import check_classifier
from graspexp.learn.geometry import surface_step
from graspexp.learn.models import is_model_uri, load_model
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.learn.training import check_trainable, out_of_bag
from graspexp.stages.collect import reference_grasps
from graspexp.stages.replay import stored_grasp
from graspexp.stages.scene import Scene
from graspexp.stages.settings import Settings
from graspexp.tracking.tracker import check_reachable


def check(scene: Scene, run_dir: Path, stages: Sequence[str]) -> None:
    """Raise ConfigError for the first problem of a job running `stages` into `run_dir`."""
    settings = scene.settings
    if len(scene.library) > 1:
        _check_set(scene, stages)
    # The objects the stages simulate, built and prepared now: each object's files, rest, hulls and sampler.
    if "collect" in stages or "audit" in stages or ("evaluate" in stages and settings.evaluate.objects is None):
        scene.members  # noqa: B018
    features = FEATURES.build(settings.features, hand=scene.gripper.geometry)
    if surface_step(features) is not None and settings.collect.sampling == "active" and "collect" in stages:
        raise ConfigError("collect.sampling", "active", "random with features=geometry",
                          "active rounds rank candidates by their pose alone; use a pose feature set for them")
    if settings.evaluate.objects is not None:
        _check_evaluated_objects(scene, "evaluate" in stages)
    if any(count < 1 for count in settings.evaluate.learning_curve):
        raise ConfigError("evaluate.learning_curve", list(settings.evaluate.learning_curve),
                          "a list of training object counts, each at least 1")
    scene.executor  # noqa: B018 - built now: executor=ray without Ray installed fails before anything runs
    check_classifier(settings.classifier, settings.seed)
    out_of_bag(CLASSIFIERS.build(settings.classifier, features=list(POSE_COLUMNS), seed=settings.seed),
               settings.train)  # train.tuning=oob needs a classifier that bags
    _check_output_dir(run_dir)
    _check_inputs(settings, run_dir, stages)
    _check_collection(settings, stages)
    if "replay" in stages:
        stored_grasp(settings)  # the file, the grasp, its scene and the film's format
    if settings.tracking.enabled and "replay" not in stages:  # a replay logs nothing
        check_reachable(settings.tracking.uri)  # the collection's trials start as the job's MLflow run opens


def _check_output_dir(run_dir: Path) -> None:
    """Fail now, not after the collection, when the run directory cannot take files."""
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=run_dir).close()
    except OSError as error:
        raise ConfigError("run directory", str(run_dir), f"a writable directory ({error.strerror})",
                          "choose another with hydra.run.dir=...") from error


def _check_inputs(settings: Settings, run_dir: Path, stages: Sequence[str]) -> None:
    """The dataset and model files the stages will read: named in the config, or this run's own when
    no earlier stage of the job makes them."""
    for stage, source in (("train", settings.train.dataset), ("audit", settings.audit.dataset)):
        key = f"{stage}.dataset"
        if stage not in stages:
            continue
        if source is not None:
            dataset = load_dataset(source, key)
            if stage == "train":
                check_trainable(dataset, settings.train, str(source))
        elif "collect" not in stages and not (run_dir / "dataset.parquet").is_file():
            raise ConfigError(key, None, f"a dataset file for stage={stage}",
                              f"e.g. {key}=outputs/runs/<run>/dataset.parquet")
    model = settings.evaluate.model
    if "evaluate" in stages and model is None and "train" not in stages and not (run_dir / "model.skops").is_file():
        raise ConfigError("evaluate.model", None, "a model for stage=evaluate",
                          "e.g. evaluate.model=outputs/runs/<run>/model.skops or models:/<model id>")
    if "evaluate" in stages and model is not None and not is_model_uri(model):
        load_model(model)
    if "collect" in stages and settings.collect.coverage_reference is not None:
        reference_grasps(settings.collect.coverage_reference)  # every file there loads
    resume = settings.collect.resume
    if "collect" in stages and isinstance(resume, str) and not Path(resume).is_dir():
        raise ConfigError("collect.resume", resume, "true, false or the run directory of an earlier collection")


def _check_collection(settings: Settings, stages: Sequence[str]) -> None:
    """What the collected grasps must hold for the stages after them, known before the first trial."""
    collect, active_settings = settings.collect, settings.active
    active = "collect" in stages and collect.sampling == "active"
    if active and active_settings.initial >= collect.num_grasps:
        raise ConfigError("active.initial", active_settings.initial, f"fewer than collect.num_grasps "
                          f"({collect.num_grasps}) with collect.sampling=active",
                          "raise collect.num_grasps (e.g. 2000) or lower active.initial and active.batch")
    own_training = "collect" in stages and "train" in stages and settings.train.dataset is None
    needs_scores = active or own_training or "evaluate" in stages
    if settings.train.target == "robust" and collect.perturbations == 0 and needs_scores:
        raise ConfigError("train.target", "robust", "grasps with robustness scores",
                          "collect them with collect.perturbations=K (K > 0)")


SET_STAGES = ("collect", "train", "evaluate")  # what an object set runs; audit, replay, pictures read one object


def _check_evaluated_objects(scene: Scene, evaluating: bool) -> None:
    """evaluate.objects changes an object set's keys, so the objects evaluated are another set."""
    if len(scene.library) < 2:
        raise ConfigError("evaluate.objects", scene.settings.evaluate.objects, "null for a single object; with an "
                          "object set, the keys evaluation changes, e.g. {split: test}")
    evaluated = scene.evaluated  # its keys checked, its objects none of the job's
    if evaluating:
        evaluated.members  # noqa: B018 - built and prepared now, as the job's own


def _check_set(scene: Scene, stages: Sequence[str]) -> None:
    """An object set collects (collect.num_grasps per object, random sampling), trains with held-out estimates
    grouped by object and evaluates per object; audits and replays read one object."""
    other = [stage for stage in stages if stage not in SET_STAGES]
    if other:
        raise ConfigError("stage", scene.settings.stage, f"collect, train or evaluate for an object set (not "
                          f"{', '.join(other)})", "audit or replay one object of it: object=<its option>")
    if scene.settings.collect.sampling != "random":
        raise ConfigError("collect.sampling", scene.settings.collect.sampling, "random for an object set")
    if "train" in stages and "rest_rpy" in declared_fields(FEATURES.get(scene.settings.features["type"])):
        raise ConfigError("features", scene.settings.features["type"], "a feature set that reads no object's rest "
                          "for an object set (pose or rotation): its members rest each their own way")

"""The composed config, checked and typed once: the stages read these settings, never the DictConfig.

Each section is a dataclass declared by the layer that uses it (the protocol by the trial, the training
scheme by training), its bounds beside its fields; the component sections (gripper, object, sampler,
features, classifier) stay mappings of a registered `type` and its parameters, checked against that
component's declared constructor. A bad value fails here, before anything is simulated, written or logged.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Annotated, Any

from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from graspexp.core.errors import ConfigError
from graspexp.core.registry import Registry
from graspexp.core.settings import Spec, check_value, declared_fields, plain, settings_from
from graspexp.learn.active import SAMPLINGS, ActiveSampling
from graspexp.learn.evaluation import EvaluateSettings
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.learn.training import TrainSettings
from graspexp.sim.audit import AuditSettings
from graspexp.sim.pictures import FILM_FORMATS
from graspexp.execution.registries import EXECUTORS
from graspexp.sim.registries import GRIPPERS, OBJECTS, SAMPLERS
from graspexp.sim.render import RenderSettings
from graspexp.sim.simulator import Perturbations
from graspexp.sim.trial import GraspProtocol
from graspexp.sim.physics import PhysicsSettings
from graspexp.tracking.report import ReportSettings
from graspexp.tracking.tracker import TrackingSettings

POSE_FEATURES = ("pose", "rotation")  # the feature sets that read only the grasp's pose: a geometry model's baseline
COMPONENTS: dict[str, Registry] = {"gripper": GRIPPERS, "object": OBJECTS, "sampler": SAMPLERS, "features": FEATURES,
                                   "classifier": CLASSIFIERS, "executor": EXECUTORS}


@dataclass(frozen=True)
class PathSettings:
    """Every filesystem root graspexp writes under, relative to the directory run.py starts in."""

    outputs: Annotated[str, Spec("runs, sweeps and the local MLflow store")] = "outputs"
    runs: Annotated[str, Spec("single runs' directories")] = "outputs/runs"
    multirun: Annotated[str, Spec("sweeps' directories")] = "outputs/multirun"


@dataclass(frozen=True)
class CollectSettings:
    """How the dataset is collected: its size, resuming, robustness nudges, sampling (the executor runs its trials)."""

    num_grasps: Annotated[int, Spec("grasps to simulate (the report's 250)", ge=1)] = 250
    progress: Annotated[bool, Spec("show a progress bar")] = True
    resume: Annotated[bool | str, Spec("true: take the finished chunks of the latest run of this scene under "
                                       "outputs/; or a run directory",
                                       allowed="true, false or the run directory of an earlier collection")] = False
    perturbations: Annotated[int, Spec("K > 0: K extra trials per grasp with its pose nudged: the robustness "
                                       "column", ge=0)] = 0
    perturb_position_std: Annotated[float, Spec("std of those nudges per axis", "m", ge=0)] = 0.005
    perturb_rotation_std: Annotated[float, Spec("std of their angle", "rad", ge=0)] = 0.05
    sampling: Annotated[str, Spec("random: grasp ids 0 to num_grasps-1; active: rounds spend num_grasps where "
                                  "the classifier is least sure (see active)", choices=SAMPLINGS)] = "random"
    coverage_reference: Annotated[str | None, Spec(
        "a dataset file, or a folder searched for dataset.parquet files: their successful grasps of this gripper and "
        "object are the reference the collect/coverage metric measures against; null: no coverage",
        allowed="a dataset file or folder, or null")] = None

    @property
    def robustness(self) -> Perturbations:
        return Perturbations(self.perturbations, self.perturb_position_std, self.perturb_rotation_std)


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
                                                   allowed="a mapping of object keys, or null")] = None
    learning_curve: Annotated[tuple[int, ...], Spec("object sets: refit the model on the first n training objects "
                                                    "(seeded order) for each n, scored on the evaluation objects "
                                                    "(learning_curve.png); empty: none",
                                                    allowed="a list of object counts >= 1")] = ()


@dataclass(frozen=True)
class AuditStageSettings(AuditSettings):
    """The label audit, and the dataset it re-executes."""

    dataset: Annotated[str | None, Spec("a dataset.parquet; null: this run's own",
                                        allowed="a dataset file path, or null")] = None


@dataclass(frozen=True)
class ReplaySettings:
    """stage=replay: one stored grasp executed again, in the GUI (sim.gui=true) or filmed into grasp_<id>.gif."""

    dataset: Annotated[str | None, Spec("a run's dataset.parquet (collected grasps) or evaluation.parquet (fresh "
                                        "ones); the scene is that run's own",
                                        allowed="the path of a run's dataset.parquet or evaluation.parquet")] = None
    grasp_id: Annotated[int | None, Spec("the grasp to replay: its grasp_id in that file", ge=0,
                                         allowed="a grasp_id of replay.dataset")] = None
    format: Annotated[str, Spec("the film's format (mp4 needs imageio's ffmpeg plugin: pip install imageio-ffmpeg)",
                                choices=FILM_FORMATS)] = "gif"
    fps: Annotated[float, Spec("film frames per simulated second, played back in real time", gt=0, le=240)] = 15.0


@dataclass(frozen=True)
class Settings:
    """One job's settings. `config`: the resolved config as composed (without `hydra`), for the record."""

    seed: Annotated[int, Spec("every random draw flows from it", ge=0, le=2**32 - 1)]
    stage: Annotated[str, Spec("what the job runs: all (collect, train, evaluate), collect, train, evaluate, "
                               "audit, report or replay")]
    gripper: Annotated[dict[str, Any], Spec("a registered gripper type and its parameters")]
    object: Annotated[dict[str, Any], Spec("a registered object type and its parameters")]
    sampler: Annotated[dict[str, Any], Spec("a registered sampler type and its parameters")]
    features: Annotated[dict[str, Any], Spec("a registered feature set and its parameters")]
    classifier: Annotated[dict[str, Any], Spec("a registered classifier, its params and grid")]
    executor: Annotated[dict[str, Any], Spec("how every stage that simulates runs its trials: here, in a process "
                                             "pool, on a Ray cluster; and how many workers")]
    sim: PhysicsSettings
    protocol: GraspProtocol
    collect: CollectSettings
    active: ActiveSampling
    train: TrainStageSettings
    evaluate: EvaluateStageSettings
    audit: AuditStageSettings
    render: RenderSettings
    replay: ReplaySettings
    tracking: TrackingSettings
    report: ReportSettings
    paths: PathSettings
    config: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_config(cls, cfg: DictConfig | Mapping[str, Any]) -> Settings:
        """Check every key of the composed config and build the settings; the first bad value is a ConfigError."""
        values = _resolved(cfg)
        lookup = _lookup(values)
        known = {f.name for f in fields(cls)} - {"config"}
        for key, value in values.items():
            if key not in known:
                raise ConfigError(key, value, f"one of the top-level keys {', '.join(sorted(known))}")
        built: dict[str, Any] = {}
        for name, declared in declared_fields(cls).items():
            if name == "config":
                continue
            value = values.get(name)
            if name in COMPONENTS:
                COMPONENTS[name].check(value or {}, lookup)
                built[name] = dict(value)
            elif is_dataclass(declared.kind):
                built[name] = settings_from(declared.kind, value, name, lookup)
            else:
                check_value(name, value, declared.kind, declared.spec, lookup)
                built[name] = value
        return cls(**built, config=values)


def _resolved(cfg: DictConfig | Mapping[str, Any]) -> dict[str, Any]:
    try:
        return {key: value for key, value in plain(cfg).items() if key != "hydra"}
    except OmegaConfBaseException as error:  # e.g. an interpolation naming a key that does not exist
        raise ConfigError(error.full_key or "config", str(error).splitlines()[0], "a value that resolves") from error


def _lookup(values: Mapping[str, Any]) -> Any:
    """A dotted key -> its value in the config (None when absent), for bounds that name other settings."""

    def find(key: str) -> Any:
        node: Any = values
        for part in key.split("."):
            if not isinstance(node, Mapping) or part not in node:
                return None
            node = node[part]
        return node

    return find

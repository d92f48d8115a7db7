"""Checking the composed config before anything is simulated, logged to MLflow or written.

A typo can otherwise surface hours into a collection, or never (a hold shorter than one step silently
becomes one step). Each key's type comes from the code that reads it: the dataclass fields of `sim`,
`protocol` and `train`, the constructor arguments of the registered gripper, object, sampler and
classifier. RULES adds ranges, and types for the keys only the pipeline reads. Then the components are
built as the stages will build them (naming unknown types, parameters and URDFs), their URDF files are
parsed, scikit-learn checks the classifier's values, and the dataset and model files the stages will
read are loaded and checked. Every failure is one ConfigError.
"""

from __future__ import annotations

import dataclasses
import operator
import re
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import UnionType
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import pybullet_data
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from graspexp.active import SAMPLINGS, ActiveSampling
from graspexp.config import cores, dataclass_from, plain
from graspexp.errors import ConfigError
from graspexp.inputs import check_trainable, evaluate_settings, load_dataset, train_settings
from graspexp.models import is_model_uri, load_model
from graspexp.evaluation import EvaluateSettings
from graspexp.registry import CLASSIFIERS, FEATURES, GRIPPERS, OBJECTS, SAMPLERS, Registry
from graspexp.simulator import POSE_COLUMNS
from graspexp.training import DECISION_THRESHOLDS, SCHEMES, SCORINGS, TARGETS, TrainSettings
from graspexp.trial import GraspProtocol
from graspexp.world import PhysicsSettings

# Worker processes each run one simulation flat out, so more of them than cores only time-slices the
# same cores; `auto` means exactly this many.
MAX_WORKERS = cores()

Bound = float | str | None  # a number, or the dotted key of the value that bounds this one


@dataclass(frozen=True)
class Rule:
    """What one key accepts beyond its type. `kind` is needed only where no component's code declares
    the type; `allowed` replaces the generated description where a range alone would say too little."""

    kind: Any = None
    gt: Bound = None
    ge: Bound = None
    lt: Bound = None
    le: Bound = None
    choices: tuple[Any, ...] = ()
    allowed: str | None = None


STEP = "sim.time_step"
RULES: dict[str, Rule] = {
    "seed": Rule(int, ge=0, le=2**32 - 1),  # scikit-learn's random_state range
    "collect.num_grasps": Rule(int, ge=1),
    "collect.workers": Rule(int | Literal["auto"], ge=1, le=MAX_WORKERS,
                            allowed=f"an integer from 1 to {MAX_WORKERS} (this machine's cores) or 'auto'"),
    "collect.progress": Rule(bool),
    "collect.resume": Rule(bool | str, allowed="true, false or the run directory of an earlier collection"),
    "collect.perturbations": Rule(int, ge=0),
    "collect.sampling": Rule(choices=SAMPLINGS),
    "active.initial": Rule(ge=1),
    "active.batch": Rule(ge=1),
    "active.candidates": Rule(ge=1),
    "collect.perturb_position_std": Rule(float, ge=0),
    "collect.perturb_rotation_std": Rule(float, ge=0),
    "evaluate.num_grasps": Rule(int, ge=1),
    "evaluate.model": Rule(str | None, allowed="a model file path or MLflow model URI, or null"),
    "train.dataset": Rule(str | None, allowed="a dataset file path, or null"),
    "audit.dataset": Rule(str | None, allowed="a dataset file path, or null"),
    "audit.grasps": Rule(int, ge=1),
    "audit.perturbations": Rule(int, ge=1),
    "audit.levels": Rule(list[Mapping[str, float]], allowed="a list of {position_std: m, rotation_std: rad}"),
    "tracking.enabled": Rule(bool),
    "train.splits": Rule(ge=1),
    "train.test_size": Rule(gt=0, lt=1),
    "train.cv_folds": Rule(ge=2),
    "train.n_jobs": Rule(int | Literal["auto"], ge=1, le=MAX_WORKERS,
                         allowed=f"an integer from 1 to {MAX_WORKERS} (this machine's cores) or 'auto'"),
    "train.target": Rule(choices=TARGETS),
    "train.scheme": Rule(choices=SCHEMES),
    "train.outer_folds": Rule(ge=2),
    "train.repeats": Rule(ge=1),
    "train.scoring": Rule(choices=SCORINGS),
    "train.decision_threshold": Rule(choices=DECISION_THRESHOLDS),
    "evaluate.top_k": Rule(ge=1),
    "evaluate.top_fraction": Rule(gt=0, le=1),
    "evaluate.importance_repeats": Rule(ge=1),
    "train.robust_threshold": Rule(ge=0, le=1),
    "sim.time_step": Rule(gt=0),
    "sim.solver_iterations": Rule(ge=1),
    "sim.global_cfm": Rule(ge=0),
    "sim.gravity": Rule(lt=0),
    "sim.settle_duration": Rule(ge=0),
    "protocol.approach_speed": Rule(gt=0),
    "protocol.lift_speed": Rule(gt=0),
    "protocol.angular_speed": Rule(gt=0),
    "protocol.ramp_duration": Rule(ge=0),
    "protocol.close_duration": Rule(ge=STEP),
    "protocol.lift_height": Rule(gt=0),
    "protocol.hold_duration": Rule(ge=STEP),
    "protocol.max_distance": Rule(gt=0),
    "protocol.check_interval": Rule(ge=STEP),
    "protocol.min_contacts": Rule(ge=0),
    "protocol.collision_displacement": Rule(gt=0),
    "protocol.collision_depth": Rule(ge=0),
    "protocol.shake_duration": Rule(ge=0),
    "protocol.shake_amplitude": Rule(ge=0),
    "protocol.shake_angle": Rule(ge=0),
    "protocol.shake_frequency": Rule(gt=0),
    "protocol.max_object_speed": Rule(gt=0),
    "protocol.max_penetration": Rule(gt=0),
    "sampler.polar_max_deg": Rule(ge=0, le=90),
    "sampler.polar_min_deg": Rule(ge=0, le="sampler.polar_max_deg"),
    "sampler.distance": Rule(gt=0),
    "sampler.orientation_noise": Rule(ge=0),
    "gripper.finger_force": Rule(gt=0),
    "gripper.finger_speed": Rule(gt=0),
    "gripper.base_force": Rule(gt=0),
    "gripper.lateral_friction": Rule(ge=0),
    "gripper.spinning_friction": Rule(ge=0),
    "object.scale": Rule(gt=0),
    "object.symmetry": Rule(int, ge=1),
    "features.symmetry": Rule(int, ge=1),
    "object.mass": Rule(gt=0),
    "object.lateral_friction": Rule(ge=0),
    "object.spinning_friction": Rule(ge=0),
    "object.rolling_friction": Rule(ge=0),
}
SETTINGS = {"sim": PhysicsSettings, "protocol": GraspProtocol, "train": TrainSettings, "evaluate": EvaluateSettings,
            "active": ActiveSampling}
COMPONENTS: dict[str, Registry] = {
    "gripper": GRIPPERS, "object": OBJECTS, "sampler": SAMPLERS, "classifier": CLASSIFIERS, "features": FEATURES}
DATASET_KEYS = {"train": "train.dataset", "audit": "audit.dataset"}  # stage -> the dataset file it may be given
_COMPARE = {"gt": (operator.gt, ">"), "ge": (operator.ge, ">="), "lt": (operator.lt, "<"), "le": (operator.le, "<=")}


def validate(cfg: DictConfig, run_dir: Path, stages: Sequence[str]) -> None:
    """Raise ConfigError for the first bad value in `cfg`, for a job running `stages` into `run_dir`."""
    values = _resolved(cfg)
    flat = _flatten(values)
    declared = _declared_types(values)
    for key, value in flat.items():
        rule = RULES.get(key, Rule())
        kind = rule.kind or declared.get(key)
        if kind is not None and not _conforms(value, kind):
            raise ConfigError(key, value, rule.allowed or _choices(rule) or _describe(kind))
    for key, rule in RULES.items():
        if key in flat:
            _check_rule(key, flat[key], rule, flat, rule.kind or declared.get(key))
    for section in ("sim", "protocol", "active"):  # train's are checked with the files it reads, below
        dataclass_from(SETTINGS[section], values[section], section)
    _check_components(values)
    _check_output_dir(run_dir)
    _check_inputs(cfg, values, run_dir, stages)


def _resolved(cfg: DictConfig) -> dict[str, Any]:
    try:
        return {key: value for key, value in plain(cfg).items() if key != "hydra"}
    except OmegaConfBaseException as error:  # e.g. an interpolation naming a key that does not exist
        raise ConfigError(error.full_key or "config", str(error).splitlines()[0], "a value that resolves") from error


def _flatten(values: Mapping[str, Any]) -> dict[str, Any]:
    """`section.key` -> value, one level deep: values such as `gripper.finger_joints` stay mappings."""
    flat: dict[str, Any] = {}
    for section, node in values.items():
        if isinstance(node, dict):
            flat.update({f"{section}.{key}": value for key, value in node.items()})
        else:
            flat[section] = node
    return flat


def _declared_types(values: Mapping[str, Any]) -> dict[str, Any]:
    """`section.key` -> the type the code reading it declares: a settings dataclass or a component's
    constructor, whose registry also names an unknown `type` here."""
    sources: dict[str, Any] = dict(SETTINGS)
    sources.update({section: registry.get(values[section].get("type")) for section, registry in COMPONENTS.items()})
    declared = {}
    for section, source in sources.items():
        target = source if dataclasses.is_dataclass(source) or not isinstance(source, type) else source.__init__
        hints = get_type_hints(target)
        declared.update({f"{section}.{name}": hint for name, hint in hints.items() if name != "return"})
    return declared


def _conforms(value: Any, kind: Any) -> bool:
    """Whether a plain config value fits a type hint; hints this does not know are left to the code."""
    origin, args = get_origin(kind), get_args(kind)
    if kind is Any:
        return True
    if origin in (Union, UnionType):
        return any(_conforms(value, arg) for arg in args)
    if origin is Literal:
        return value in args
    if kind is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if origin is tuple and args and args[-1] is not Ellipsis:
        return isinstance(value, (list, tuple)) and len(value) == len(args) and all(map(_conforms, value, args))
    if origin in (tuple, list, Sequence):
        return isinstance(value, (list, tuple)) and all(_conforms(item, args[0]) for item in value if args)
    if origin in (dict, Mapping):
        return isinstance(value, Mapping) and all(_conforms(v, args[1]) for v in value.values() if args)
    return isinstance(value, kind) if isinstance(kind, type) else True


def _describe(kind: Any) -> str:
    origin, args = get_origin(kind), get_args(kind)
    if origin in (Union, UnionType):
        return " or ".join(_describe(arg) for arg in args)
    if origin is Literal:
        return " or ".join(map(repr, args))
    if origin is tuple and args and args[-1] is not Ellipsis:
        return f"a list of {len(args)} {'numbers' if all(arg in (int, float) for arg in args) else 'values'}"
    if origin in (tuple, list, Sequence):
        return "a list"
    if origin in (dict, Mapping):
        return f"a mapping to {_describe(args[1])}" if args and args[1] is not Any else "a mapping"
    names = {bool: "true or false", int: "an integer", float: "a number", str: "a string", type(None): "null"}
    return names.get(kind, getattr(kind, "__name__", str(kind)))


def _choices(rule: Rule) -> str:
    return f"one of {', '.join(map(str, rule.choices))}" if rule.choices else ""


def _check_rule(key: str, value: Any, rule: Rule, flat: Mapping[str, Any], kind: Any) -> None:
    if rule.choices and value not in rule.choices:
        raise ConfigError(key, value, rule.allowed or _choices(rule))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return  # a non-number that passed the type check, such as workers=auto
    bounds = [(name, getattr(rule, name)) for name in _COMPARE if getattr(rule, name) is not None]
    limits = [(name, flat.get(bound) if isinstance(bound, str) else bound) for name, bound in bounds]
    if all(limit is None or _COMPARE[name][0](value, limit) for name, limit in limits):
        return
    texts = [f"{_COMPARE[name][1]} {bound} ({flat.get(bound)})" if isinstance(bound, str) else
             f"{_COMPARE[name][1]} {bound}" for name, bound in bounds]
    noun = "an integer" if kind is int else "a number"
    raise ConfigError(key, value, rule.allowed or f"{noun} {' and '.join(texts)}")


def _check_components(values: Mapping[str, Any]) -> None:
    """Build each component as the stages will, then check what building does not: URDF contents and
    the classifier's parameter values."""
    for section in ("gripper", "object", "sampler", "features"):
        component = COMPONENTS[section].build(values[section])
        urdf = getattr(component, "urdf", None)
        if urdf is not None:
            _check_urdf(f"{section}.urdf", values[section]["urdf"], urdf, getattr(component, "finger_joints", ()))
    _check_classifier(values["classifier"], values["seed"])


def _check_urdf(key: str, value: str, path: Path, joints: Collection[str]) -> None:
    """The file parses as a URDF, every mesh it names exists where PyBullet looks, and it has the
    joints the gripper's YAML drives. PyBullet's own parser tolerates blank or NUL padding; so does this."""
    try:
        robot = ET.fromstring(path.read_bytes().strip(b" \t\r\n\0"))
    except ET.ParseError as error:
        raise ConfigError(key, value, "a URDF file that parses as XML", f"{path}: {error}") from error
    if robot.tag != "robot":
        raise ConfigError(key, value, "a URDF file, whose root element is <robot>", f"{path} has <{robot.tag}>")
    for mesh in robot.iter("mesh"):
        name = mesh.get("filename", "").removeprefix("package://")
        if not any((root / name).is_file() for root in (path.parent, Path(pybullet_data.getDataPath()))):
            raise ConfigError(key, value, "a URDF whose mesh files exist", f"{path} names the missing mesh {name}")
    found = sorted({joint.get("name") for joint in robot.iter("joint")})
    missing = sorted(set(joints) - set(found))
    if missing:
        raise ConfigError("gripper.finger_joints", missing, f"joints of {path.name}: {found}")


def _check_classifier(classifier: Mapping[str, Any], seed: int) -> None:
    """Build it (naming unknown parameters and grid keys), then let scikit-learn judge each value of
    `params` and `grid` alone, so a message names the one bad value rather than the whole set."""
    tunable = CLASSIFIERS.build(classifier, features=list(POSE_COLUMNS), seed=seed)
    if not tunable.grid:
        raise ConfigError("classifier.grid", classifier.get("grid"), "at least one candidate",
                          "e.g. classifier.grid=[{n_estimators:[100]}]")
    estimator = type(tunable.pipeline.named_steps["classifier"])
    values = [("classifier.params", name, value) for name, value in (classifier.get("params") or {}).items()]
    values += [("classifier.grid", key.removeprefix("classifier__"), value)
               for grid in tunable.grid for key, candidates in grid.items() for value in candidates]
    for key, name, value in values:
        try:
            estimator().set_params(**{name: value})._validate_params()  # scikit-learn's own parameter check
        except (TypeError, ValueError) as error:
            found = re.search(r"must be (.*?)\. Got", str(error))
            raise ConfigError(f"{key}.{name}", value, found.group(1) if found else str(error)) from error


def _check_output_dir(run_dir: Path) -> None:
    """Fail now, not after the collection, when the run directory cannot take files."""
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=run_dir).close()
    except OSError as error:
        raise ConfigError("run directory", str(run_dir), f"a writable directory ({error.strerror})",
                          "choose another with hydra.run.dir=...") from error


def _check_inputs(cfg: DictConfig, values: Mapping[str, Any], run_dir: Path, stages: Sequence[str]) -> None:
    """The dataset and model files the stages will read: named in the config, or this run's own when
    no earlier stage of the job makes them."""

    settings = train_settings(cfg)  # names unknown train keys
    evaluate_settings(cfg)  # and evaluate keys
    for stage, key in DATASET_KEYS.items():
        source = values[stage].get("dataset")
        if stage not in stages:
            continue
        if source is not None:
            dataset = load_dataset(source, key)
            if stage == "train":
                check_trainable(dataset, settings, str(source))
        elif "collect" not in stages and not (run_dir / "dataset.parquet").is_file():
            raise ConfigError(key, None, f"a dataset file for stage={stage}",
                              f"e.g. {key}=outputs/runs/<run>/dataset.parquet")
    model = values["evaluate"].get("model")
    if "evaluate" in stages and model is None and "train" not in stages and not (run_dir / "model.skops").is_file():
        raise ConfigError("evaluate.model", None, "a model for stage=evaluate",
                          "e.g. evaluate.model=outputs/runs/<run>/model.skops or models:/<model id>")
    if "evaluate" in stages and model is not None and not is_model_uri(model):
        load_model(str(model))
    _check_collection(values, stages, settings)
    resume = values["collect"].get("resume")
    if "collect" in stages and isinstance(resume, str) and not Path(resume).is_dir():
        raise ConfigError("collect.resume", resume, "true, false or the run directory of an earlier collection")


def _check_collection(values: Mapping[str, Any], stages: Sequence[str], settings: TrainSettings) -> None:
    """What the collected grasps must hold for the stages after them, known before the first trial."""
    collect = values["collect"]
    active = "collect" in stages and collect["sampling"] == "active"
    if active and values["active"]["initial"] >= collect["num_grasps"]:
        raise ConfigError("active.initial", values["active"]["initial"], f"fewer than collect.num_grasps "
                          f"({collect['num_grasps']}) with collect.sampling=active",
                          "raise collect.num_grasps (e.g. 2000) or lower active.initial and active.batch")
    own_training = "collect" in stages and "train" in stages and values["train"].get("dataset") is None
    needs_scores = active or own_training or "evaluate" in stages
    if settings.target == "robust" and collect["perturbations"] == 0 and needs_scores:
        raise ConfigError("train.target", "robust", "grasps with robustness scores",
                          "collect them with collect.perturbations=K (K > 0)")

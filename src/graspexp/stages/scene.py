"""A scene: one job's checked settings and the components they name, each built once in this process (the checks,
the stages and the run's name share them; worker processes build their own from the plain `spec`).

Datasets and models carry the scene they were made in (`record`), so a stage that reads another run's file takes
that scene, not the configured default: a PR2-on-cube model is evaluated on PR2-on-cube grasps, and its run is
named and tagged so. A scene the command line sets that differs from the file's is an error naming both, unless
evaluate.other_scene asks to evaluate a model on another scene (a new object, say).
"""

from __future__ import annotations

import logging
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from graspexp.core.errors import ConfigError, GraspexpError
from graspexp.core.settings import declared_fields
from graspexp.execution.registries import EXECUTORS
from graspexp.learn.registries import FEATURES
from graspexp.sim.camera import DepthCamera, Observation, observed
from graspexp.sim.objects.library import ObjectLibrary, library_of
from graspexp.sim.objects.object_type import ObjectType, Rest, rest_alone
from graspexp.sim.registries import CAMERAS, GRIPPERS, OBJECTS
from graspexp.sim.samplers import NoCandidate, RestingSurface, build_sampler
from graspexp.sim.simulator import SceneSpec, Simulator
from graspexp.stages.settings import Settings
from graspexp.stages.stage import Input, Source, Stage
from graspexp.tracking.naming import configured_names, sampler_name

log = logging.getLogger("graspexp")

SECTIONS = ("gripper", "object", "sampler", "protocol", "sim")  # what a scene is, as the run composed it
RUN_CONFIG = Path(".hydra") / "config.yaml"  # where a run directory keeps its composed config
NOT_SCENE = {"gui", "cache_dir"}  # whether a window shows it (and where files written before paths.assets went, which
# older files' scenes name): the same trials either way


@dataclass
class Scene:
    """`settings` and, built on first use, the components they name; `names` is what runs, tags and datasets call
    them: the built components' own names. The object option names a library (graspexp.sim.objects.library): one
    object type or many, each a member scene of its own, exactly the scene of a run of that object alone."""

    settings: Settings
    _observation: Observation | None = field(default=None, init=False, repr=False, compare=False)

    @cached_property
    def spec(self) -> SceneSpec:
        """The scene as plain data for worker processes."""
        return SceneSpec(**self.trial_fields(self.settings.object), robustness=self.settings.collect.robustness)

    def trial_fields(self, objects: Mapping[str, Any]) -> dict[str, Any]:
        """What every spec of the job's trials holds (graspexp.sim.simulator.TrialsSpec), of the object (set)
        `objects`."""
        s = self.settings
        return {"gripper": s.gripper, "object": objects, "sampler": s.sampler, "physics": s.sim,
                "protocol": s.protocol, "seed": s.seed, "assets": s.paths.assets, "plugins": tuple(s.plugins),
                "camera": s.camera}

    @cached_property
    def gripper(self) -> Any:
        s = self.settings
        return GRIPPERS.build(s.gripper, physics=s.sim, cache_dir=s.paths.assets)  # its URDF checked, a made hand written

    @cached_property
    def library(self) -> ObjectLibrary:
        """The object types the object option names: its one object, or a set's members (as configs, unbuilt)."""
        return library_of(self.settings.object)

    @cached_property
    def object(self) -> ObjectType:
        """The object type of a member scene (one object: its settings' object is one type's config)."""
        return OBJECTS.build(self.settings.object, cache_dir=self.settings.paths.assets)

    @cached_property
    def features(self) -> Any:
        """The feature set, built once: on the hand's geometry, and on the object's rest where it reads one (of one
        object: a set's members rest each their own way)."""
        s = self.settings
        reads_rest = "rest_rpy" in declared_fields(FEATURES.get(s.features["type"]))
        rest = {"rest_rpy": self.rest_rpy} if reads_rest and len(self.library) == 1 else {}
        return FEATURES.build(s.features, hand=self.gripper.geometry, **rest)

    @cached_property
    def executor(self) -> Any:
        """What runs the job's trials, every simulating stage's (graspexp.execution.executors): built once, so it
        tallies what it ran and a Ray cluster is joined once."""
        return EXECUTORS.build(self.settings.executor)

    @cached_property
    def member_scenes(self) -> tuple[Scene, ...]:
        """One scene per object type of the library, unprepared: this scene itself for a library that is its one
        object, sharing what it built."""
        return tuple(self if entry == self.settings.object else
                     Scene(replace(self.settings, object=entry, config={**self.settings.config, "object": entry}))
                     for entry in self.library.entries)

    @cached_property
    def members(self) -> tuple[Scene, ...]:
        """The member scenes that can be prepared (built, their decomposition made and cached, their rest found, a
        candidate drawn). A member that cannot be is named in a warning and left out, unless more than half cannot
        (a library of one object: its own error)."""
        prepared, failed = [], []
        for scene in self.member_scenes:
            try:
                scene.prepare()
            except GraspexpError as error:
                if len(self.member_scenes) == 1:
                    raise
                failed.append((str(scene.settings.object.get("name")), str(error)))
                continue
            prepared.append(scene)
        for name, problem in failed:
            log.warning("object %s left out of the set: %s", name, problem)
        if 2 * len(failed) > len(self.member_scenes):
            raise ConfigError("object", self.library.name, "a set most of whose objects can be prepared",
                              f"{len(failed)} of {len(self.member_scenes)} cannot, first {failed[0][0]} "
                              f"({failed[0][1]})")
        return tuple(prepared)

    def prepare(self) -> None:
        """Build what a member's trials need and check it: its object type, its rest, its collision hulls (what its
        surface file and the antipodal sampler read) and a candidate of its sampler on it."""
        self.rest_rpy  # noqa: B018
        self.object.collision_hulls()
        self.check_candidates()

    @cached_property
    def evaluated(self) -> Scene:
        """The scene evaluation simulates (`evaluation_scene`), built once: the checks prepare its members (settled,
        sampled) and the evaluate stage simulates them."""
        return evaluation_scene(self)

    @cached_property
    def rest(self) -> Rest:
        """How a member's object rests, found in a world of its own exactly as every world of the scene finds it."""
        return rest_alone(self.settings.sim, self.object)

    @cached_property
    def sampler(self) -> Any:
        """A member's sampler on its object where the trials find it at rest: the one this process's simulators of
        the member draw from, built once (a worker builds its own, the same)."""
        obj, cfg = self.object, self.settings.sampler
        return build_sampler(cfg, self.gripper.geometry,
                             lambda: RestingSurface.of(obj, cfg["type"], self.rest.pose, self.rest.centre),
                             lambda: self.observation(f"sampler={cfg['type']}"))

    @cached_property
    def camera(self) -> DepthCamera | None:
        """The job's camera, built once (None: camera=none, the planner reads full surfaces)."""
        return CAMERAS.build(self.settings.camera)

    def observation(self, wanted_by: str) -> Observation:
        """A member's views by the job's camera, made once in this process (`wanted_by`: what needs them, for the
        error of a job without a camera)."""
        if self._observation is None:
            s = self.settings
            self._observation = observed(s.camera, self.object, self.rest, s.seed, wanted_by)
        return self._observation

    def check_candidates(self) -> None:
        """A ConfigError unless the sampler draws a candidate on the object at rest: a set's member it cannot sample
        is left out, not failed grasp by grasp in the workers. The draw is a throwaway one: no trial's candidates
        change."""
        try:
            self.sampler.sample(np.random.default_rng(0))
        except NoCandidate as error:
            raise error.config_error() from None

    def simulator(self) -> Simulator:
        """A simulator of a member scene in this process, of the components it built."""
        return Simulator(self.spec, gripper=self.gripper, obj=self.object, sampler=self.sampler)

    @cached_property
    def rest_rpy(self) -> tuple[float, float, float]:
        """The orientation the scene's one object rests in: approach maps measure directions from its vertical (a
        rest that is found is settled for, so once); a library of several has none."""
        if len(self.library) > 1:
            raise ConfigError("object", self.library.name, "a single object: its members rest each their own way",
                              "features and pictures that read an object's rest take one object, not a set")
        (scene,) = self.member_scenes
        kind = scene.object
        return kind.rest_rpy if kind.rest_rpy is not None else scene.rest.pose.rpy

    @property
    def record(self) -> dict[str, Any]:
        """The scene as plain data, with the seed its grasp ids were drawn from, for the files the job writes."""
        return _scene_of(self.settings.config)

    @property
    def names(self) -> dict[str, str]:
        """The gripper's and the object's names (as every dataset row records them), the sampler's option name and
        the classifier's type."""
        return {**configured_names(self.settings.config), "gripper": self.gripper.name, "object": self.library.name}


def described(scene: Mapping[str, Any]) -> str:
    """A scene in a few words: gripper=two object=cube sampler=hemisphere."""
    return f"gripper={scene['gripper'].get('name')} object={scene['object'].get('name')} " \
           f"sampler={sampler_name(scene['sampler'])}"


def carried_scene(source: str, read: Input | Source) -> dict[str, Any] | None:
    """The scene the file `source` of a stage's input carries, else the one of the run directory it sits in, else
    None."""
    scene = read.scene(source) if isinstance(read, Source) else None
    folder = Path(source).parent
    if scene is None and (folder / RUN_CONFIG).is_file():
        scene = _scene_of(OmegaConf.to_container(_run_config(folder), resolve=True))
    return scene


def _run_config(folder: Path) -> Any:
    """A run folder's composed config as Hydra saved it, each component named as the run named it: a name left to
    its option (`${hydra:runtime.choices.<group>}`) is that option, which the folder's hydra.yaml records."""
    config = OmegaConf.load(folder / RUN_CONFIG)
    record = folder / RUN_CONFIG.with_name("hydra.yaml")
    choices = OmegaConf.load(record).hydra.runtime.choices if record.is_file() else {}
    for group, option in choices.items():
        node = config.get(group) if group in config else None
        if OmegaConf.is_dict(node) and "name" in node and OmegaConf.is_interpolation(node, "name"):
            node.name = option
    return config


def _scene_of(config: Mapping[str, Any]) -> dict[str, Any]:
    """What of a composed config is its scene: its SECTIONS and the seed its grasp ids are drawn from."""
    return {key: config[key] for key in (*SECTIONS, "seed") if key in config}


def of_source(settings: Settings, stages: Sequence[Stage], chosen: Collection[str] = ()) -> Settings:
    """The settings with the scene of the file a job's one stage reads, if it declares a Source (train.dataset,
    evaluate.model, audit.dataset, replay.dataset), where the command line did not set its sections (`chosen`: the
    sections it set, graspexp.config.set_sections). A section set that differs from the file's is a ConfigError,
    unless the Source's setting allows it (evaluate.other_scene; a model's scene is its data's: training or auditing
    in another is always a mistake), or the objects are ones a model of several did not train on. An input that is
    reached once the job's run opens (an MLflow model URI) is judged then (`check_carried`); a file that does not
    exist, by the checks."""
    source = stages[0].source if len(stages) == 1 else None
    value = None if source is None else _lookup(settings, source.input.key)
    if value is None or source.input.loaded_later(str(value)) or not Path(str(value)).is_file():
        return settings
    values = dict(settings.config)
    scene = carried_scene(str(value), source)
    if scene is None:
        log.warning("%s=%s carries no scene: the configured one (%s) is taken as its own", source.input.key, value,
                    described(values))
        return settings
    differs = _differing(scene, values, source)
    asked = [section for section in differs if section in chosen]
    _judge(source, str(value), scene, values, asked, settings,
           source.novel(str(value)) if source.novel is not None and asked == ["object"] else None)
    taken = [section for section in differs if section not in asked]
    if not taken:
        return settings
    log.info("%s: its own scene taken, %s (%s)", source.input.key, described(scene), ", ".join(taken))
    return Settings.from_config({**values, **{section: _kept(scene[section], values[section])
                                              if isinstance(values.get(section), Mapping) else scene[section]
                                              for section in taken}})


def _lookup(settings: Settings, key: str) -> Any:
    """A dotted settings key's value: `evaluate.model`."""
    section, _, name = key.partition(".")
    return getattr(getattr(settings, section), name)


def _kept(theirs: Mapping[str, Any], ours: Mapping[str, Any]) -> dict[str, Any]:
    """The file's section, with this job's keys that are not of the scene (its window)."""
    return {**{key: value for key, value in theirs.items() if key not in NOT_SCENE},
            **{key: ours[key] for key in NOT_SCENE if key in ours}}


def check_carried(source: Source, scene: Mapping[str, Any] | None, settings: Settings,
                  novel: list[str] | None = None) -> None:
    """An input reached once the job's run opened (an MLflow model URI) is of the job's scene, unless its Source
    allows another, or (`novel`: its objects) it may be asked of others: its scene could not be taken before the job
    chose its own."""
    if scene is not None:
        _judge(source, str(_lookup(settings, source.input.key)), scene, settings.config,
               _differing(scene, settings.config, source), settings, novel)


def _held_out(key: str, value: Any, trained: list[str], evaluated: list[str]) -> None:
    """A ConfigError naming `key`, `value` and the shared objects unless a model of `trained` objects is evaluated on
    `evaluated` ones it did not see."""
    shared = sorted(set(trained) & set(evaluated))
    if shared:
        raise ConfigError(key, value, f"objects the model was not trained on; {len(shared)} of these {len(evaluated)} are "
                          f"among its {len(trained)} training objects ({', '.join(shared[:5])}"
                          f"{' ...' if len(shared) > 5 else ''})",
                          "evaluate on held-out objects (e.g. object.split=test for a model of the train split), or "
                          "add evaluate.other_scene=true to evaluate on them on purpose")


def evaluation_scene(scene: Scene) -> Scene:
    """The scene evaluation simulates: the job's, or with evaluate.objects its object set's keys changed so (the
    held-out objects of a novel-object study), sharing none of the job's objects unless evaluate.other_scene."""
    settings = scene.settings
    changes = settings.evaluate.objects
    if changes is None:
        return scene
    evaluated = {**settings.object, **changes}
    try:
        OBJECTS.check(evaluated)
        library_of(evaluated)  # the set it makes: its objects named, none missing
    except ConfigError as error:
        raise error.moved("object.", "evaluate.objects.") from None
    if not settings.evaluate.other_scene:
        _held_out("evaluate.objects", changes, library_of(settings.object).names(), library_of(evaluated).names())
    return Scene(replace(settings, object=evaluated, config={**settings.config, "object": evaluated}))


def _differing(scene: Mapping[str, Any], values: Mapping[str, Any], source: Source | None = None) -> list[str]:
    sections = (*SECTIONS, "seed") if source is not None and source.seed else SECTIONS
    return [section for section in sections if section in scene and _differs(scene[section], values[section])]


def _judge(source: Source, value: str, scene: Mapping[str, Any], values: Mapping[str, Any], asked: list[str],
           settings: Settings, novel: list[str] | None) -> None:
    """A ConfigError naming both scenes when the sections `asked` differ from the file's, unless the Source's
    setting allows it (then a warning that says so), or only the objects differ and the file is a model that may be
    asked of objects it never saw (Source.novel): evaluated on none of its own objects, that is the novel-object
    study, which needs no flag."""
    if not asked:
        return
    key, what = source.input.key, source.input.what
    allowed = source.allowed is not None and bool(_lookup(settings, source.allowed))
    if not allowed and novel is not None and asked == ["object"]:
        trained = novel or library_of(scene["object"]).names()
        _held_out("object", values["object"].get("name"), trained, library_of(values["object"]).names())
        return
    wanted = {**scene, **{section: values[section] for section in asked}}
    if not allowed:
        raise ConfigError(key, value, f"{what} of the scene the command line sets; it was made with "
                          f"{described(scene)} and this job asks for {described(wanted)} (differing in "
                          f"{_differences(scene, values, asked)})",
                          f"drop the {', '.join(asked)} overrides to use its own scene"
                          + (f", or add {source.allowed}=true to evaluate it on this one on purpose"
                             if source.allowed is not None else ""))
    log.warning("%s: %s of %s used on another scene on purpose, %s (differing in %s)", key, what, described(scene),
                described(wanted), ", ".join(asked))


def _differences(scene: Mapping[str, Any], values: Mapping[str, Any], sections: list[str]) -> str:
    """The first few keys whose values differ, file's then job's: `protocol.hold_duration 0.5 vs 3.0`."""
    found = [f"{section} {scene[section]!r} vs {values[section]!r}" for section in sections
             if not isinstance(scene[section], Mapping)]
    found += [f"{section}.{key} {scene[section][key]!r} vs {values[section][key]!r}" for section in sections
              if isinstance(scene[section], Mapping) for key in scene[section].keys() & values[section].keys() - NOT_SCENE
              if _differs(scene[section][key], values[section][key])]
    return ", ".join(sorted(found)[:3]) + (f" and {len(found) - 3} more" if len(found) > 3 else "")


def _differs(theirs: Any, ours: Any) -> bool:
    """Whether two sections differ in a key both have (an older file may not list a key added since, whose
    default it then had)."""
    if isinstance(theirs, Mapping) and isinstance(ours, Mapping):
        return any(_differs(theirs[key], ours[key]) for key in theirs.keys() & ours.keys() - NOT_SCENE)
    return theirs != ours

"""A scene: one job's checked settings and the components they name, each built once in this process (the checks,
the stages and the run's name share them; worker processes build their own from the plain `spec`).

Datasets and models carry the scene they were made in (`record`), so a stage that reads another run's file takes
that scene, not the configured default: a PR2-on-cube model is evaluated on PR2-on-cube grasps, and its run is
named and tagged so. A scene the command line sets that differs from the file's is an error naming both, unless
the stage's `other_scene` flag asks for it.
"""

from __future__ import annotations

import logging
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from graspexp.core.errors import ConfigError
from graspexp.dataset import dataset_scene
from graspexp.learn.models import is_model_uri, load_model, model_scene
from graspexp.sim.registries import GRIPPERS, OBJECTS
from graspexp.sim.simulator import SceneSpec
from graspexp.sim.world import rest_orientation
from graspexp.stages.settings import Settings

log = logging.getLogger("graspexp")

SECTIONS = ("gripper", "object", "sampler", "protocol", "sim")  # what a scene is, as the run composed it
RUN_CONFIG = Path(".hydra") / "config.yaml"  # where a run directory keeps its composed config
NOT_SCENE = {"cache_dir", "gui"}  # where generated files go and whether a window shows it: the same trials either way


@dataclass
class Scene:
    """`settings` and, built on first use, the gripper and object they name; `names` is what runs, tags and
    datasets call them: the built components' own names."""

    settings: Settings

    @cached_property
    def spec(self) -> SceneSpec:
        """The scene as plain data for worker processes."""
        s = self.settings
        return SceneSpec(gripper=s.gripper, object=s.object, sampler=s.sampler, physics=s.sim, protocol=s.protocol,
                         seed=s.seed, robustness=s.collect.robustness)

    @cached_property
    def gripper(self) -> Any:
        return GRIPPERS.build(self.settings.gripper, physics=self.settings.sim)  # its URDF checked, a made hand written

    @cached_property
    def object(self) -> Any:
        return OBJECTS.build(self.settings.object)

    @cached_property
    def rest_rpy(self) -> tuple[float, float, float]:
        """The orientation the object rests in: approach maps measure directions from its vertical (a rest that
        is found is settled for, so once)."""
        return rest_orientation(self.settings.sim, self.object)

    @property
    def record(self) -> dict[str, Any]:
        """The scene as plain data, with the seed its grasp ids were drawn from, for the files the job writes."""
        config = self.settings.config
        return {key: config[key] for key in (*SECTIONS, "seed") if key in config}

    @property
    def names(self) -> dict[str, str]:
        """The gripper's and the object's names (as every dataset row records them), the sampler's option name and
        the classifier's type."""
        return {"gripper": self.gripper.name, "object": self.object.name, "sampler": str(self.settings.sampler["name"]),
                "classifier": str(self.settings.classifier["type"])}


def described(scene: Mapping[str, Any]) -> str:
    """A scene in a few words: gripper=two object=cube sampler=hemisphere."""
    sampler = scene["sampler"]
    return f"gripper={scene['gripper'].get('name')} object={scene['object'].get('name')} " \
           f"sampler={sampler.get('name', sampler.get('type'))}"


def carried_scene(source: str, key: str) -> dict[str, Any] | None:
    """The scene a dataset or model file carries, else the one of the run directory it sits in, else None."""
    if key == "evaluate.model":
        scene = model_scene(load_model(source))
    else:
        scene = dataset_scene(source, key) if Path(source).is_file() else None
    run_config = Path(source).parent / RUN_CONFIG
    if scene is None and not is_model_uri(source) and run_config.is_file():
        values = OmegaConf.to_container(OmegaConf.load(run_config), resolve=True)
        scene = {key: values[key] for key in (*SECTIONS, "seed") if key in values}
    return scene


def of_source(settings: Settings, chosen: Collection[str] | None = None) -> Settings:
    """The settings with the scene of the file the job's stage reads (train.dataset, evaluate.model) where the
    command line did not set its sections (`chosen`: the sections it set; None: every section is as the caller
    wants it). A section set that differs from the file's is a ConfigError unless `other_scene` allows it."""
    stage, values = settings.stage, dict(settings.config)
    read = {"train": ("train.dataset", settings.train.dataset, settings.train.other_scene),
            "evaluate": ("evaluate.model", settings.evaluate.model, settings.evaluate.other_scene)}
    if stage not in read or read[stage][1] is None:
        return settings
    key, source, allowed = read[stage]
    scene = carried_scene(str(source), key)
    if scene is None:
        log.warning("%s=%s carries no scene: the configured one (%s) is taken as its own", key, source,
                    described(values))
        return settings
    differs = [section for section in SECTIONS if section in scene and _differs(scene[section], values[section])]
    asked = [section for section in differs if chosen is None or section in chosen]
    what = "a model" if key == "evaluate.model" else "a dataset"
    wanted = {**scene, **{section: values[section] for section in asked}}
    if asked and not allowed:
        raise ConfigError(key, str(source), f"{what} of the scene the command line sets; it was made with "
                          f"{described(scene)} and this job asks for {described(wanted)} (differing in "
                          f"{', '.join(asked)})",
                          f"drop the {', '.join(asked)} overrides to use its own scene, or add "
                          f"{key.split('.')[0]}.other_scene=true to use it in this scene on purpose")
    if asked:
        log.warning("%s: %s of %s used on another scene on purpose, %s (differing in %s)", key, what,
                    described(scene), described(wanted), ", ".join(asked))
    taken = [section for section in differs if section not in asked]
    if not taken:
        return settings
    log.info("%s: its own scene taken, %s (%s)", key, described(scene), ", ".join(taken))
    return Settings.from_config({**values, **{section: scene[section] for section in taken}})


def _differs(theirs: Any, ours: Any) -> bool:
    """Whether two sections differ in a key both have (an older file may not list a key added since, whose
    default it then had)."""
    if isinstance(theirs, Mapping) and isinstance(ours, Mapping):
        return any(_differs(theirs[key], ours[key]) for key in theirs.keys() & ours.keys() - NOT_SCENE)
    return theirs != ours

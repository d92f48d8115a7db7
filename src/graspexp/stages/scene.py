"""A scene: one job's checked settings and the components they name, each built once in this process (the checks,
the stages and the run's name share them; worker processes build their own from the plain `spec`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

from graspexp.sim.registries import GRIPPERS, OBJECTS
from graspexp.sim.simulator import SceneSpec
from graspexp.sim.world import rest_orientation
from graspexp.stages.settings import Settings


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
    def names(self) -> dict[str, str]:
        """The gripper's and the object's names (as every dataset row records them), the sampler's and the
        classifier's types."""
        return {"gripper": self.gripper.name, "object": self.object.name, "sampler": str(self.settings.sampler["type"]),
                "classifier": str(self.settings.classifier["type"])}

"""The simulation's component registries: YAML names a `type` from one of these."""

from __future__ import annotations

from graspexp.core.registry import Registry

# A gripper may take the run's physics settings (graspexp.sim.physics.PhysicsSettings), e.g. to size its parts for them.
# Every hand and object type may take the folder files it generates go to (cache_dir: paths.assets, one for every run).
GRIPPERS = Registry("gripper", ["graspexp.sim.grippers"], runtime=("physics", "cache_dir"))
OBJECTS = Registry("object", ["graspexp.sim.objects"], runtime=("cache_dir",))
# A sampler may take the hand's geometry, the object's surface at rest and the camera's view of it
# (graspexp.sim.samplers.build_sampler).
SAMPLERS = Registry("sampler", ["graspexp.sim.samplers"], runtime=("surface", "hand", "view"))
# A camera renders what a planner sees of the object (graspexp.sim.camera); `none` is no camera, the full surface.
CAMERAS = Registry("camera", ["graspexp.sim.camera"])
# A scene is what stands on the table: one object alone, or several (graspexp.sim.clutter).
SCENES = Registry("scene", ["graspexp.sim.clutter"])

"""The simulation's component registries: YAML names a `type` from one of these."""

from __future__ import annotations

from graspexp.core.registry import Registry

# A gripper may take the run's physics settings (graspexp.sim.physics.PhysicsSettings), e.g. to size its parts for them.
GRIPPERS = Registry("gripper", ["graspexp.sim.grippers.urdf", "graspexp.sim.grippers.sdf",
                                 "graspexp.sim.grippers.parallel_jaw"], runtime=("physics",))
OBJECTS = Registry("object", ["graspexp.sim.objects.urdf", "graspexp.sim.objects.mesh", "graspexp.sim.objects.library"])
# A sampler may take the hand's geometry and the object's surface at rest (graspexp.sim.samplers.build_sampler).
SAMPLERS = Registry("sampler", ["graspexp.sim.samplers"], runtime=("surface", "hand"))

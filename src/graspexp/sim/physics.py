"""The physics every world shares: the solver's settings, an empty world with its ground plane, friction anchors,
and what a friction parameter means for any body (a hand's links, an object).

Everything a body of the simulation is made of imports this module, never the world: the world imports them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from pybullet_utils.bullet_client import BulletClient

from graspexp.core.settings import Spec

# What a body's friction parameters mean and accept, for every hand's and object's Parameters.
LateralFriction = Annotated[float, Spec("friction coefficient", ge=0)]
SpinningFriction = Annotated[float, Spec("torsional friction", "m", ge=0)]
RollingFriction = Annotated[float, Spec("rolling friction", "m", ge=0)]


@dataclass(frozen=True)
class PhysicsSettings:
    """Solver settings. `global_cfm` softens contacts slightly, which keeps grasps from chattering;
    `deterministic_overlapping_pairs` sorts contact pairs so results do not depend on memory layout;
    `friction_anchors` pins each sticking contact where it first touched: without it a held object creeps
    out of the fingers by solver drift, and when it falls depends on the last micrometre of the grasp."""

    time_step: Annotated[float, Spec("simulation step", "s", gt=0)] = 1.0 / 240.0
    solver_iterations: Annotated[int, Spec("constraint solver iterations per step", ge=1)] = 50
    global_cfm: Annotated[float, Spec("constraint force mixing: softens contacts", ge=0)] = 1e-3
    deterministic_overlapping_pairs: Annotated[bool, Spec("sort contact pairs: results independent of memory "
                                                          "layout")] = True
    friction_anchors: Annotated[bool, Spec("pin sticking contacts where they touched")] = True
    gravity: Annotated[float, Spec("gravity along z", "m/s^2", lt=0)] = -9.81
    settle_duration: Annotated[float, Spec("time the object settles before the first trial", "s", ge=0)] = 1.0
    gui: Annotated[bool, Spec("open PyBullet's GUI and pace trials in real time (needs a display)")] = False


def build_ground(client: BulletClient, physics: PhysicsSettings) -> int:
    """An empty world with the solver settings and the ground plane; returns the plane's body id."""
    client.resetSimulation()
    client.setGravity(0.0, 0.0, physics.gravity)
    client.setPhysicsEngineParameter(
        fixedTimeStep=physics.time_step,
        numSolverIterations=physics.solver_iterations,
        globalCFM=physics.global_cfm,
        deterministicOverlappingPairs=int(physics.deterministic_overlapping_pairs),
    )
    return client.loadURDF("plane.urdf")


def anchor_friction(client: BulletClient, physics: PhysicsSettings, body: int) -> None:
    if physics.friction_anchors:
        for link in range(-1, client.getNumJoints(body)):
            client.changeDynamics(body, link, frictionAnchor=1)

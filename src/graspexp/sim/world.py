"""The simulated world: one PyBullet client, a ground plane, a body of each object type placed in it, and one hand
with what carries it.

The bodies are loaded once. Every trial starts from that scene restored, with each object put back in the pose it
settled into at start-up. PyBullet's `restoreState` puts back poses and velocities but not Bullet's contact caches,
whose points from the last trial warm-start the next one's contacts, so outcomes depended on trial history.
Stepping twice with the bodies parked far apart empties them first. A trial then ends bit for bit as it does as the
first trial of a new world (tested), and no URDF is reloaded per trial.
"""

from __future__ import annotations

import copy
import time
from typing import Self

import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from graspexp.sim.carriers import Carrier, FloatingBase
from graspexp.sim.engine import connect
from graspexp.sim.grippers.hand import Hand
from graspexp.sim.objects.object_type import ObjectInstance, ObjectType, Rest, settle
from graspexp.sim.physics import PhysicsSettings, anchor_friction, build_ground
from graspexp.sim.pose import Pose


class CachedClient(BulletClient):
    """A BulletClient that keeps each function wrapper it makes. BulletClient builds a new one on every
    attribute access (about 1 us), and a trial makes thousands of calls."""

    def __getattr__(self, name: str) -> object:
        attribute = super().__getattr__(name)
        if name != "disconnect":  # BulletClient marks itself disconnected when this is looked up
            setattr(self, name, attribute)
        return attribute


# Where the object and the gripper wait while contact caches empty: far from the plane and each other.
PARKED = ((50.0, 0.0, 50.0), (-50.0, 0.0, 50.0))
FLUSH_STEPS = 2  # one parked step left a cached contact in a measured case; two leave none


class Ground:
    """One PyBullet client with the ground plane and a hand on its carrier, what every world has; the trial also reads
    a world's `object` (the instance it grasps and judges), its `rest` and `reset(tcp)`. A World holds one object; a
    table of several is graspexp.sim.clutter's."""

    object: ObjectInstance
    rest: Rest

    def __init__(self, physics: PhysicsSettings, gripper: Hand) -> None:
        self.physics = physics
        self.gripper = copy.copy(gripper)  # this world's: loading it gives it this world's client and body
        self.carrier: Carrier = FloatingBase(self.gripper)  # what moves the hand: its free base, held by a constraint
        self.client = connect(CachedClient, gui=physics.gui)
        self.client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.steps = 0  # simulation steps taken by trials, for benchmarks
        self.plane = build_ground(self.client, physics)

    @property
    def rest_pose(self) -> Pose:
        return self.rest.pose

    @property
    def object_centre(self) -> tuple[float, float, float]:
        """The grasp aim point in the world, with the object at rest."""
        return self.rest.centre

    def step(self) -> None:
        self.steps += 1
        self.client.stepSimulation()
        if self.physics.gui:
            time.sleep(self.physics.time_step)

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class World(Ground):
    """A ground with one object; `reset(tcp)` restores the scene with the gripper's TCP at `tcp`. `object` is the
    instance of the object type the trials grasp, resting as `rest` says."""

    def __init__(self, physics: PhysicsSettings, obj: ObjectType, gripper: Hand) -> None:
        super().__init__(physics, gripper)
        self.rest = settle(self.client, physics, obj)
        self.object, self._scene = self._build_scene(obj)

    def _build_scene(self, obj: ObjectType) -> tuple[ObjectInstance, int]:
        """Plane, object and gripper, loaded once with nothing touching; returns the object and the saved state."""
        self.plane = build_ground(self.client, self.physics)
        instance = ObjectInstance.load(obj, self.client, Pose(PARKED[0]))
        anchor_friction(self.client, self.physics, instance.body)
        anchor_friction(self.client, self.physics, self.gripper.load(self.client, Pose(PARKED[1])))
        return instance, self.client.saveState()

    @property
    def object_centre_local(self) -> tuple[float, float, float]:
        """The centre of the object's bounding box at rest, in its own frame: where grasps aim."""
        return self.rest.centre_local

    def reset(self, tcp: Pose) -> None:
        """The scene as built, the object as it settled, the gripper open with its TCP at `tcp`."""
        c = self.client
        self.carrier.release()
        for body, position in zip((self.object.body, self.gripper.body), PARKED):
            c.resetBasePositionAndOrientation(body, position, (0.0, 0.0, 0.0, 1.0))
        for _ in range(FLUSH_STEPS):
            c.stepSimulation()
        c.restoreState(self._scene)
        state = self.rest.state
        self.object.place(state.pose, state.linear_velocity, state.angular_velocity)
        self.carrier.place(tcp)

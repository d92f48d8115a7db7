"""Tables of several objects, as VGN builds them: `packed` (each standing as modelled, at a random yaw, where it
overlaps no other, within a bounded number of tries, so a scene may hold fewer than asked) and `pile` (dropped one by
one into a box that is then taken away); `single` is one object alone, the world every collection and evaluation
simulates. A `ClutterWorld` holds such a table and the hand, and runs a grasp on one of its objects with the trial
every single-object run uses (graspexp.sim.trial), the neighbours in the hand's way.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Annotated, Any

import numpy as np

from graspexp.core.settings import Spec
from graspexp.sim.grippers.hand import Hand
from graspexp.sim.objects.object_type import REST_SPEED, REST_SPIN, BodyState, ObjectInstance, ObjectType, Rest
from graspexp.sim.physics import PhysicsSettings, anchor_friction
from graspexp.sim.pose import Pose
from graspexp.sim.registries import SCENES
from graspexp.sim.render import Camera, render
from graspexp.sim.samplers import GraspCandidate
from graspexp.sim.trial import GraspProtocol, TrialResult, run_trial
from graspexp.sim.world import FLUSH_STEPS, PARKED, Ground

HAND_PARKED = Pose(PARKED[1])  # where the hand waits while the table settles: far from everything
PARKED_ROW = 1.0  # m between the objects parked in a row while contact caches empty (World.reset's reason)
LIFTED = 0.05  # m: an object held this much above where it lay has been lifted with the hand
SETTLE_CAP = 2.0  # s: a table settles until its objects are at rest, at most this long after `settle_duration`
WALL = 0.01  # m: the pile's box walls' half thickness
TABLE_VIEW = ((0.0, 0.0, 0.17), -60.0, 20.0, 0.65)  # pictures of a table: target, azimuth, elevation (deg), distance


@SCENES.register("single")
def single_object() -> None:
    """One object alone on the ground: every collection and evaluation's world (no table of several)."""
    return None


@dataclass(frozen=True, kw_only=True)
class ClutterParameters:
    """What a table of objects holds and where."""

    objects: Annotated[int, Spec("objects drawn for a table (packed: fewer where no place is found)", ge=1)] = 5
    workspace: Annotated[float, Spec("side of the square of table the objects are placed in, centred on the origin; "
                                     "an object pushed out of it counts as not cleared", "m", gt=0)] = 0.3
    scale_min: Annotated[float | None, Spec("smallest scale an object is drawn at; null: its own (the set's)",
                                            allowed="a number > 0 or null", gt=0)] = None
    scale_max: Annotated[float | None, Spec("largest scale an object is drawn at; null: scale_min",
                                            allowed="a number >= scene.scale_min or null", ge="scene.scale_min",
                                            gt=0)] = None
    tries: Annotated[int, Spec("placements tried per object before it is left out (packed)", ge=1)] = 12
    settle_duration: Annotated[float, Spec("time the table settles after placing (then until at rest)", "s",
                                           gt=0)] = 1.0


class ClutterScene(ABC):
    """A table of objects: `layout` places a drawn list of object types in a world and lets it settle."""

    Parameters = ClutterParameters

    def __init__(self, **parameters: Any) -> None:
        self.p = self.Parameters(**parameters)

    def scaled(self, entries: Sequence[Mapping[str, Any]], rng: np.random.Generator) -> list[dict[str, Any]]:
        """The drawn objects' configs, each at a scale drawn uniformly from scale_min (null: its own) to scale_max
        (null: scale_min), or as they are when neither is set."""
        p = self.p
        if p.scale_min is None and p.scale_max is None:
            return [dict(entry) for entry in entries]
        scaled = []
        for entry in entries:
            low = p.scale_min if p.scale_min is not None else float(entry.get("scale", 1.0))
            high = p.scale_max if p.scale_max is not None else low
            scaled.append({**entry, "scale": float(rng.uniform(low, high))})
        return scaled

    @abstractmethod
    def layout(self, world: ClutterWorld, kinds: Sequence[ObjectType], rng: np.random.Generator) -> None:
        """Place `kinds` on the table of `world`, drawing from `rng`, and let them settle."""

    def within(self, position: Sequence[float]) -> bool:
        """Whether a point lies over the workspace (the table that counts)."""
        return max(abs(position[0]), abs(position[1])) <= self.p.workspace / 2.0 and position[2] > -0.05

    def _spot(self, rng: np.random.Generator, half: float) -> tuple[float, float]:
        x, y = rng.uniform(-half, half, size=2)
        return float(x), float(y)


@SCENES.register("packed")
class PackedScene(ClutterScene):
    """Objects standing as modelled (or in their `rest_rpy`), each at a random yaw and a random spot of the inner
    half of the workspace, lowered onto the table; a spot where it overlaps one placed before is tried again, up to
    `tries` times, then the object is left out."""

    def layout(self, world: ClutterWorld, kinds: Sequence[ObjectType], rng: np.random.Generator) -> None:
        for kind in kinds:
            upright = Pose.from_xyz_rpy((0.0, 0.0, 0.0), kind.rest_rpy or (0.0, 0.0, 0.0))
            for _ in range(self.p.tries):
                x, y = self._spot(rng, self.p.workspace / 4.0)
                turn = Pose.from_xyz_rpy((0.0, 0.0, 0.0), (0.0, 0.0, float(rng.uniform(-math.pi, math.pi))))
                instance = world.add(kind, Pose((x, y, 0.0)) * turn * upright)
                world.lower_onto_table(instance)
                if not world.overlapping(instance):
                    break
                world.remove(instance)
        world.settle(self.p.settle_duration)
        world.remove_outside(self.within)


@SCENES.register("pile")
class PileScene(ClutterScene):
    """Objects dropped one by one in random orientations into a box of half the workspace's side, each left to fall
    still before the next; then the box is taken away and the pile settles."""

    def layout(self, world: ClutterWorld, kinds: Sequence[ObjectType], rng: np.random.Generator) -> None:
        half = self.p.workspace / 4.0
        walls = world.box(half, height=0.15)
        for kind in kinds:
            x, y = self._spot(rng, half * 0.6)
            q = rng.normal(size=4)
            world.add(kind, Pose((x, y, 0.25), tuple((q / np.linalg.norm(q)).tolist())))
            world.settle(self.p.settle_duration / 2.0)
        for wall in walls:
            world.client.removeBody(wall)
        world.settle(self.p.settle_duration)
        world.remove_outside(self.within)


@dataclass(frozen=True)
class Attempt:
    """What one grasp among neighbours did: the trial on its target, the objects it lifted (the target and any lifted
    with it), how far it pushed the farthest-pushed neighbour (m), and the objects that ended off the workspace."""

    target: str
    result: TrialResult
    lifted: tuple[str, ...]
    neighbour_push: float
    pushed_out: tuple[str, ...]


class ClutterWorld(Ground):
    """One PyBullet client with the ground, the hand and a table of objects. `freeze()` records the table as it lies
    now; every grasp starts from it restored (`reset`), with its contact caches emptied first as World.reset empties
    them. To the trial it is a World whose object is the grasp's target (`aim`) and whose rest is the target as it
    lies on the table."""

    def __init__(self, physics: PhysicsSettings, gripper: Hand) -> None:
        super().__init__(physics, gripper)
        if not physics.gui:  # the camera takes the table as the plane z = 0: unrendered, a view costs half (same pixels)
            self.client.changeVisualShape(self.plane, -1, rgbaColor=[1.0, 1.0, 1.0, 0.0])
        anchor_friction(self.client, physics, self.gripper.load(self.client, HAND_PARKED))
        self.carrier.place(HAND_PARKED)
        self._probe = self.client.createCollisionShape(self.client.GEOM_SPHERE, radius=1e-4)  # a point, for `nearest`
        self.instances: list[ObjectInstance] = []  # on the table, in the order placed
        self._lying: dict[int, BodyState] = {}
        self._state = -1

    # building the table
    def add(self, kind: ObjectType, frame: Pose) -> ObjectInstance:
        instance = ObjectInstance.load(kind, self.client, frame)
        anchor_friction(self.client, self.physics, instance.body)
        self.instances.append(instance)
        return instance

    def remove(self, instance: ObjectInstance) -> None:
        self.client.removeBody(instance.body)
        self.instances.remove(instance)

    def lower_onto_table(self, instance: ObjectInstance) -> None:
        """Its lowest point just above the ground, where settle drops a lone object from."""
        lowest = self.client.getAABB(instance.body)[0][2]
        frame = instance.frame()
        instance.place(Pose((frame.position[0], frame.position[1], frame.position[2] - lowest + 0.002),
                            frame.orientation))

    def overlapping(self, instance: ObjectInstance) -> bool:
        """Whether it touches or penetrates another object on the table."""
        return any(self.client.getClosestPoints(instance.body, other.body, 0.0)
                   for other in self.instances if other is not instance)

    def box(self, half: float, height: float) -> list[int]:
        """Four static walls around the square of half-side `half` about the origin; returns their bodies."""
        c = self.client
        walls = []
        for axis in (0, 1):
            for side in (-1.0, 1.0):
                extents = [half + 2 * WALL, half + 2 * WALL, height / 2.0]
                extents[axis] = WALL
                centre = [0.0, 0.0, height / 2.0]
                centre[axis] = side * (half + WALL)
                shape = c.createCollisionShape(c.GEOM_BOX, halfExtents=extents)
                walls.append(c.createMultiBody(0.0, shape, -1, centre))
        return walls

    def settle(self, duration: float) -> None:
        """Step `duration`, then on until every object is at rest (at most SETTLE_CAP more)."""
        c, dt = self.client, self.physics.time_step
        for _ in range(max(1, round(duration / dt))):
            c.stepSimulation()
        for _ in range(round(SETTLE_CAP / dt)):
            if all(math.hypot(*linear) < REST_SPEED and math.hypot(*angular) < REST_SPIN
                   for linear, angular in (c.getBaseVelocity(o.body) for o in self.instances)):
                return
            c.stepSimulation()

    def remove_outside(self, within: Any) -> list[str]:
        """Take off every object whose frame is no longer over the workspace; returns their names."""
        out = [o for o in self.instances if not within(o.frame().position)]
        for instance in out:
            self.remove(instance)
        return [o.name for o in out]

    def freeze(self) -> None:
        """The table as it lies now is where every grasp starts."""
        c = self.client
        self._lying = {o.body: BodyState(o.frame(), *map(tuple, c.getBaseVelocity(o.body))) for o in self.instances}
        self._state = c.saveState()

    # what the trial reads of a World
    @property
    def bodies(self) -> list[int]:
        return [o.body for o in self.instances]

    def aim(self, instance: ObjectInstance) -> None:
        """Make `instance` the object the next trial grasps and judges: its rest is how it lies on the table."""
        self.client.restoreState(self._state)
        low, high = self.client.getAABB(instance.body)
        pose = self._lying[instance.body].pose
        centre = tuple((a + b) / 2.0 for a, b in zip(low, high))
        self.object = instance
        self.rest = Rest(self._lying[instance.body], (pose.inverse() * Pose(centre)).position,
                         instance.kind.approach_depth_at(high[2] - low[2]), math.dist(low, high) / 2.0)

    def reset(self, tcp: Pose) -> None:
        """The table as frozen, the hand open with its TCP at `tcp`."""
        c = self.client
        self.carrier.release()
        c.resetBasePositionAndOrientation(self.gripper.body, HAND_PARKED.position, (0.0, 0.0, 0.0, 1.0))
        for k, instance in enumerate(self.instances):
            c.resetBasePositionAndOrientation(instance.body, (PARKED[0][0], PARKED_ROW * k, PARKED[0][2]), (0.0, 0.0, 0.0, 1.0))
        for _ in range(FLUSH_STEPS):
            c.stepSimulation()
        c.restoreState(self._state)
        for instance in self.instances:
            state = self._lying[instance.body]
            instance.place(state.pose, state.linear_velocity, state.angular_velocity)
        self.carrier.place(tcp)

    def nearest(self, point: Sequence[float], reach: float = 0.05) -> ObjectInstance | None:
        """The object whose collision shapes lie nearest `point` (world, m), within `reach`, as the table is frozen."""
        c = self.client
        c.restoreState(self._state)
        found = [(min(p[8] for p in points), o) for o in self.instances
                 if (points := c.getClosestPoints(-1, o.body, reach, collisionShapeA=self._probe,
                                                  collisionShapePositionA=list(point)))]
        return min(found, key=lambda pair: pair[0])[1] if found else None

    def trial(self, candidate: GraspCandidate, about: Sequence[float], target: ObjectInstance,
              protocol: GraspProtocol, observe: Callable[[str], None] | None = None) -> TrialResult:
        """The trial of a candidate whose offset is from the point `about` (world) on `target`, from the frozen
        table (`observe`: run_trial's)."""
        self.aim(target)
        offset = np.asarray(about) + np.asarray(candidate.offset) - np.asarray(self.object_centre)
        return run_trial(self, replace(candidate, offset=tuple(offset.tolist())), protocol, observe)

    def moved(self, target: ObjectInstance, result: TrialResult) -> tuple[list[ObjectInstance], float]:
        """What a trial on `target` just did to the table: the objects it lifted (on a success, the target and any
        held up with it) and how far it pushed the farthest-pushed neighbour (m)."""
        c = self.client
        lifted = [o for o in self.instances if result.success and
                  o.frame().position[2] > self._lying[o.body].pose.position[2] + LIFTED and
                  (o is target or c.getContactPoints(self.gripper.body, o.body))]
        push = max((math.dist(o.frame().position, self._lying[o.body].pose.position)
                    for o in self.instances if o is not target and o not in lifted), default=0.0)
        return lifted, push

    def attempt(self, candidate: GraspCandidate, about: Sequence[float], target: ObjectInstance,
                protocol: GraspProtocol, within: Any, observe: Callable[[str], None] | None = None) -> Attempt:
        """`trial`; then the lifted objects are taken away (a success), the hand is parked, the table settles, what
        left the workspace is taken off, and the table is frozen again."""
        result = self.trial(candidate, about, target, protocol, observe)
        lifted, push = self.moved(target, result)
        names = tuple(o.name for o in lifted)
        for instance in lifted:
            self.remove(instance)
        self.carrier.place(HAND_PARKED)
        self.settle(0.0)
        out = tuple(self.remove_outside(within))
        self.freeze()
        return Attempt(target.name, result, names, push, out)

    def picture(self, width: int, height: int) -> np.ndarray:
        """The table and the hand now, from TABLE_VIEW's place, the table drawn (the camera leaves it out)."""
        c = self.client
        c.changeVisualShape(self.plane, -1, rgbaColor=[1.0, 1.0, 1.0, 1.0])
        try:
            return render(c, Camera.around(*TABLE_VIEW, width=width, height=height)).rgb
        finally:
            if not self.physics.gui:
                c.changeVisualShape(self.plane, -1, rgbaColor=[1.0, 1.0, 1.0, 0.0])


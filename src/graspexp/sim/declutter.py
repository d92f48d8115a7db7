"""The declutter benchmark's rounds (VGN's and GIGA's): a table of objects is built, then, until it is clear, no
candidate is found or `max_failures` grasps in a row have failed, the camera observes it, a planner picks one grasp
among candidates drawn on the view, the grasp is executed, and what it lifted is taken away. A round is the unit of
work of the executors: its table, views and candidates all draw from (seed, DECLUTTER_STREAM, round), so a round's
rows are the same in any process, and every planner meets the same tables (graspexp.sim.tables builds them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any, Protocol

import numpy as np

from graspexp.core.geometry import quaternion_facing
from graspexp.sim.camera import Observation
from graspexp.sim.clutter import Attempt, ClutterWorld
from graspexp.sim.grippers.hand import HandGeometry
from graspexp.sim.samplers import GraspCandidate, facing_with_axis
from graspexp.sim.tables import CANDIDATE_KEY, CENTRE, Draw, Tables, TablesSpec, tcp_of

DECLUTTER_STREAM = 3  # grasps draw from 0 (collection) and 1 (evaluation), the cameras of single objects from 2
NO_GRASP = "none"  # the outcome of a round's only row when no grasp was tried in it
TOP_DOWN_START = 0.15  # m above its aim a top-down grasp starts


class Watch(Protocol):
    """What pictures see of a round as it runs: each grasp's view and the candidate picked, each phase of its trial,
    and what it did, the table as it then lies."""

    def seen(self, attempt: int, view: Observation, candidate: GraspCandidate, score: float) -> None: ...

    def phase(self, attempt: int, name: str, world: ClutterWorld) -> None: ...

    def done(self, attempt: int, world: ClutterWorld, outcome: Attempt) -> None: ...


class Planner(Protocol):
    """Picks the grasp a round executes from what the camera saw: the candidate and its score (NaN: none given), or
    None when it has none."""

    name: str

    def plan(self, view: Observation, draw: Draw, hand: HandGeometry, count: int) \
            -> tuple[GraspCandidate, float] | None: ...


@dataclass(frozen=True)
class RandomCandidate:
    """The sampler's first candidate: the yardstick a ranking must beat."""

    name: str = "random"

    def plan(self, view: Observation, draw: Draw, hand: HandGeometry, count: int) \
            -> tuple[GraspCandidate, float] | None:
        drawn = draw(1)
        return (drawn[0], math.nan) if drawn else None


@dataclass(frozen=True)
class HighestPoint:
    """A rule with no learning: top-down at the highest point the camera saw, closing across the narrower spread of
    the cloud around it (within `radius` and `band` below it), the TCP `depth` below the top (at most halfway to the
    table)."""

    name: str = "highest"
    radius: float = 0.03
    band: float = 0.03
    depth: float = 0.02

    def plan(self, view: Observation, draw: Draw, hand: HandGeometry, count: int) \
            -> tuple[GraspCandidate, float] | None:
        points = view.points
        if len(points) == 0:
            return None
        top = points[np.argmax(points[:, 2])]
        near = points[(np.linalg.norm(points[:, :2] - top[:2], axis=1) <= self.radius) &
                      (points[:, 2] >= top[2] - self.band)]
        spread = np.cov(near[:, :2].T) if len(near) > 2 else np.eye(2)
        minor = np.linalg.eigh(spread)[1][:, 0]
        axis = np.array([minor[0], minor[1], 0.0])
        down = np.array([0.0, 0.0, -1.0])
        orientation = facing_with_axis(down, axis, hand.closing_axis) if hand.closing_axis is not None else \
            quaternion_facing(down, math.atan2(axis[1], axis[0]))
        aim = top - [0.0, 0.0, min(self.depth, top[2] / 2.0)]
        return GraspCandidate(tuple(down.tolist()), orientation, TOP_DOWN_START,
                              tuple((aim - np.asarray(view.target)).tolist()), 0.0), math.nan


@dataclass(frozen=True, kw_only=True)
class RoundsSpec(TablesSpec):
    """A planner's declutter rounds: the planner, how many candidates it draws per view, and when a round gives up."""

    planner: Planner
    candidates: int = 64
    max_failures: int = 2

    def simulator(self) -> Rounds:
        return Rounds(self)


class Rounds(Tables):
    """Runs the rounds of a RoundsSpec, a world of its own per round."""

    stream = DECLUTTER_STREAM
    spec: RoundsSpec

    def run_round(self, round_id: int, watch: Watch | None = None) -> list[dict[str, Any]]:
        """The round's rows, one per grasp tried (one `none` row if it tried none), each with how the round ended;
        `watch` sees it run (it moves nothing)."""
        s = self.spec
        world = self.built_table(round_id)
        try:
            placed = [o.name for o in world.instances]
            rows: list[dict[str, Any]] = []
            failures, ended = 0, "clear"
            while world.instances:
                if failures >= s.max_failures:
                    ended = "failures"
                    break
                attempt = len(rows)
                view = self.view(world, round_id, attempt)
                planned = s.planner.plan(view, self.draw(view, self.rng(round_id, CANDIDATE_KEY, attempt)),
                                         self.hand.geometry, s.candidates)
                if planned is None:
                    ended = "no candidate"
                    break
                candidate, score = planned
                target = world.nearest(tcp_of(candidate)[:3], reach=self.table.p.workspace)
                if target is None:
                    ended = "no candidate"
                    break
                observe = None
                if watch is not None:
                    watch.seen(attempt, view, candidate, score)
                    observe = partial(watch.phase, attempt, world=world)
                done = world.attempt(candidate, CENTRE, target, s.protocol, self.table.within, observe)
                if watch is not None:
                    watch.done(attempt, world, done)
                rows.append({"attempt": attempt, "target": done.target, "outcome": done.result.outcome.value,
                             "success": done.result.success, "lifted": ",".join(done.lifted),
                             "lifted_count": len(done.lifted), "neighbour_push": done.neighbour_push,
                             "pushed_out": len(done.pushed_out), "score": score})
                failures = 0 if done.result.success else failures + 1
            if not rows:
                rows.append({"attempt": -1, "outcome": NO_GRASP, "success": False, "lifted_count": 0, "pushed_out": 0})
            if not placed:
                ended = "nothing placed"
            common = {"grasp_id": round_id, "gripper": self.hand.name, "object": s.object.get("name"),
                      "planner": s.planner.name, "scene": self.scene_name,
                      "placed": len(placed), "objects": ",".join(placed), "ended": ended}
            return [{**common, **row} for row in rows]
        finally:
            world.close()

def round_task(rounds: Rounds, ids: list[int]) -> list[dict[str, Any]]:
    """A chunk of round ids -> their rows."""
    return [row for round_id in ids for row in rounds.run_round(round_id)]


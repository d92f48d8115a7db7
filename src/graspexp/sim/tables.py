"""Grasps on tables of objects (scene=pile or packed): what the declutter rounds (graspexp.sim.declutter) and the
collection on tables share, the table drawn, laid out and frozen, the camera's view of it and the candidates drawn on
that view; and the collection itself, each candidate tried from the table as it settled, the neighbours in the hand's
way. A table is the unit of work of the executors: everything about it draws from (seed, its stream, table id), so
its rows are the same in any process.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from graspexp.sim.camera import Observation
from graspexp.sim.clutter import ClutterScene, ClutterWorld
from graspexp.sim.objects.library import library_of
from graspexp.sim.registries import CAMERAS, GRIPPERS, OBJECTS, SCENES
from graspexp.sim.samplers import GraspCandidate, NoCandidate, build_sampler
from graspexp.sim.simulator import TrialsSpec, approach_polar, failed_row, pose_columns, result_row

TABLE_STREAM = 4  # single objects' grasps draw from 0 and 1, their cameras from 2, the declutter rounds from 3
LAYOUT_KEY, VIEW_KEY, CANDIDATE_KEY = 0, 1, 2  # sub-keys after the table: its layout, each view, each view's candidates
CENTRE = (0.0, 0.0, 0.0)  # the workspace's centre on the table: where the camera looks
Draw = Callable[[int], list[GraspCandidate]]  # k -> the view's first k candidates (fewer where the sampler gives out)
NOTHING_PLACED = "no object could be placed on the table"


def tcp_of(candidate: GraspCandidate, centre: tuple[float, float, float] = CENTRE) -> np.ndarray:
    """Where a candidate drawn about `centre` means the TCP to close, as x, y, z, qx, qy, qz, qw (world)."""
    aim = np.asarray(centre) + np.asarray(candidate.offset)
    position = aim + (candidate.depth or 0.0) * np.asarray(candidate.direction)
    return np.concatenate([position, candidate.orientation])


@dataclass(frozen=True, kw_only=True)
class TablesSpec(TrialsSpec):
    """Plain-data description of tables and the hand that grasps on them, cheap to send to worker processes: a
    TrialsSpec whose object is the set the tables are drawn from, and the table (`scene`)."""

    scene: Mapping[str, Any]
    sees: bool = field(default=True, init=False)  # candidates drawn on the camera's views: the camera is of the trials


class Tables:
    """A spec's hand, camera, table kind and object set, built once; each table is built in a world of its own, so a
    table is the same whichever tables this process built before it. `stream`: what the tables draw from."""

    stream: ClassVar[int] = TABLE_STREAM

    def __init__(self, spec: TablesSpec) -> None:
        self.spec = spec
        self.hand = GRIPPERS.build(spec.gripper, physics=spec.physics, cache_dir=spec.assets)
        self.camera = CAMERAS.build(spec.camera)
        self.table: ClutterScene = SCENES.build(spec.scene)
        self.entries = library_of(spec.object).entries

    @property
    def scene_name(self) -> str:
        return str(self.spec.scene.get("name", self.spec.scene["type"]))

    def rng(self, table_id: int, *keys: int) -> np.random.Generator:
        return np.random.default_rng([self.spec.seed, self.stream, table_id, *keys])

    def draw(self, view: Observation, rng: np.random.Generator) -> Draw:
        """The view's candidates, drawn one after the other from `rng` by the spec's sampler."""
        sampler = build_sampler(self.spec.sampler, self.hand.geometry, lambda: None, lambda: view)

        def first(k: int) -> list[GraspCandidate]:
            drawn: list[GraspCandidate] = []
            try:
                while len(drawn) < k:
                    drawn.append(sampler.sample(rng))
            except NoCandidate:
                pass
            return drawn

        return first

    def built_table(self, table_id: int) -> ClutterWorld:
        """The table, laid out and frozen: objects drawn from the set without repetition, at their scales."""
        rng = self.rng(table_id, LAYOUT_KEY)
        picked = rng.choice(len(self.entries), size=self.table.p.objects, replace=False)
        kinds = [OBJECTS.build(entry, cache_dir=self.spec.assets)
                 for entry in self.table.scaled([self.entries[int(i)] for i in picked], rng)]
        world = ClutterWorld(self.spec.physics, self.hand)
        self.table.layout(world, kinds, rng)
        world.freeze()
        return world

    def view(self, world: ClutterWorld, table_id: int, *keys: int) -> Observation:
        """The camera's view of the table as it lies, its noise from (table, VIEW_KEY, *keys)."""
        return self.camera.observe(world.client, CENTRE, world.bodies, self.rng(table_id, VIEW_KEY, *keys))

    def close(self) -> None:
        """Nothing stays open between tables."""


@dataclass(frozen=True, kw_only=True)
class TableGraspsSpec(TablesSpec):
    """A collection on tables: `grasps` candidates drawn on each table's one view."""

    grasps: int = 20

    def simulator(self) -> TableGrasps:
        return TableGrasps(self)


class TableGrasps(Tables):
    """Runs a collection's tables: each candidate tried from the table as it settled (ClutterWorld's reset), so a
    label does not depend on the candidates tried before it. A row per candidate, the table's name its `object` (the
    cloud its features read is the table's view, views/<table>.npz) and the object it grasped its `target`; poses in
    the table's frame, the world's, as the view's points are."""

    def name(self, table_id: int) -> str:
        return f"{self.scene_name}_{table_id:04d}"

    def run_table(self, table_id: int) -> list[dict[str, Any]]:
        s = self.spec
        world = self.built_table(table_id)
        try:
            placed = [o.name for o in world.instances]
            common = {"grasp_id": table_id, "gripper": self.hand.name, "object": self.name(table_id),
                      "scene": self.scene_name, "placed": len(placed), "objects": ",".join(placed)}

            def failed(reason: str, **more: Any) -> dict[str, Any]:
                return {**failed_row(self.hand.name, self.name(table_id), table_id, reason), **common, **more}

            if not placed:
                return [failed(NOTHING_PLACED)]
            drawn = self.draw(self.view(world, table_id), self.rng(table_id, CANDIDATE_KEY))(s.grasps)
            if not drawn:
                return [failed(f"the sampler found no candidate on its view ({s.sampler['type']})")]
            rows = []
            for k, candidate in enumerate(drawn):
                target = world.nearest(tcp_of(candidate)[:3], reach=self.table.p.workspace)
                if target is None:
                    rows.append(failed("no object near its TCP", candidate=k))
                    continue
                result = world.trial(candidate, CENTRE, target, s.protocol)
                lifted, push = world.moved(target, result)
                rows.append({**common, "candidate": k, "target": target.name, **result_row(result),
                             **pose_columns(world.rest_pose * result.grasp_in_object),
                             "approach_polar": approach_polar(candidate), "lifted": ",".join(o.name for o in lifted),
                             "lifted_count": len(lifted), "neighbour_push": push})
            return rows
        finally:
            world.close()

    def table_view(self, table_id: int) -> Observation:
        """The view the table's candidates were drawn on, made again (the same table, the same noise)."""
        world = self.built_table(table_id)
        try:
            return self.view(world, table_id)
        finally:
            world.close()


def table_task(tables: TableGrasps, ids: list[int]) -> list[dict[str, Any]]:
    """A chunk of table ids -> their rows."""
    return [row for table_id in ids for row in tables.run_table(table_id)]

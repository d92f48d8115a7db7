"""What a declutter round costs (issue 40), on one core, and where its time goes. Feeds docs/benchmarks.md,
"Declutter".

--rounds rounds of each scene (packed, pile) by one planner (`--planner`: random, highest, or model with --model),
in this process, each phase timed as it runs: the world (client, ground, hand), the table (drop and settle), the
views (render and cloud), the planner (candidates drawn on the view, scored by a model), the grasp trials, and what
follows each (the lifted objects taken away, the table settling, frozen again). Then the seconds per grasp of the
same hand's trials among neighbours against its trials of objects alone (the collection's, --grasps each), and what
a collection on tables (collect.tables: --tables tables of each scene, --grasps candidates on each) costs a grasp,
its tables' building and views included, against the collection of objects alone.

    python -m benchmarks.declutter                                   # as in the docs: the Franka hand, random
    python -m benchmarks.declutter --planner model --model outputs/runs/<run>/model.skops
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks.lab import Load, print_machine

PHASES = ("world", "table", "views", "planner", "trials", "after")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--planner", default="random", choices=("random", "highest", "model"))
    parser.add_argument("--model", type=Path, default=Path("model.skops"))
    parser.add_argument("--grasps", type=int, default=20, help="trials per object alone and per table, as the "
                        "collection's")
    parser.add_argument("--tables", type=int, default=3, help="tables of each scene collected on")
    parser.add_argument("overrides", nargs="*", default=["gripper=panda"])
    args = parser.parse_args()
    from graspexp.config import compose
    from graspexp.sim import clutter
    from graspexp.sim.camera import DepthCamera
    from graspexp.sim.simulator import COLLECT_STREAM
    from graspexp.stages.declutter import planner_named, rounds_spec
    from graspexp.stages.scene import Scene
    from graspexp.stages.settings import Settings
    from graspexp.stages.tables import table_grasps_spec

    print_machine()
    load = Load()
    spent: dict[str, float] = defaultdict(float)
    _time(clutter.ClutterWorld, "__init__", "world", spent)
    for kind in (clutter.PackedScene, clutter.PileScene):
        _time(kind, "layout", "table", spent)
    _time(DepthCamera, "observe", "views", spent)
    _time(clutter.ClutterWorld, "trial", "trials", spent, counted=True)
    _time(clutter.ClutterWorld, "attempt", "after", spent)  # the trial's share is taken off below
    planner = planner_named(args.planner, args.model.resolve())
    _time(type(planner), "plan", "planner", spent)
    for scene in ("packed", "pile"):
        built = Scene(Settings.from_config(compose(["experiment=clutter", f"scene={scene}", *args.overrides])))
        rounds = rounds_spec(built, planner).simulator()
        spent.clear()
        rows, started = [], time.perf_counter()
        for round_id in range(args.rounds):
            rows += rounds.run_round(round_id)
        total = time.perf_counter() - started
        spent["after"] -= spent["trials"]
        grasps = sum(1 for row in rows if row["attempt"] >= 0)
        print(f"{scene}, {args.planner}, {' '.join(args.overrides)}: {args.rounds} rounds, {grasps} grasps, "
              f"{total / args.rounds:.2f} s a round, {total / max(grasps, 1):.2f} s a grasp")
        print("  " + ", ".join(f"{name} {spent[name] / args.rounds:.3f} s" for name in PHASES) +
              f", other {(total - sum(spent[name] for name in PHASES)) / args.rounds:.3f} s (a round)")
        trial_s, step_ms = spent["trials"] / max(grasps, 1), 1000 * spent["trials"] / max(spent["steps"], 1)
        print(f"  trials: {spent['steps'] / max(grasps, 1):.0f} steps a grasp, {step_ms:.3f} ms a step")
    alone, alone_step_ms = _alone(Scene(Settings.from_config(compose(["experiment=clutter", "object.split=test", "object.limit=5",
                                                       *args.overrides]))), args.grasps, COLLECT_STREAM)
    print(f"a grasp among neighbours: {trial_s:.3f} s, {step_ms:.3f} ms a step (the last scene's); alone, as "
          f"collected: {alone:.3f} s ({100 * (trial_s / alone - 1):+.0f} %), {alone_step_ms:.3f} ms a step "
          f"({100 * (step_ms / alone_step_ms - 1):+.0f} %)")
    for scene in ("packed", "pile"):
        built = Scene(Settings.from_config(compose(["experiment=clutter", f"scene={scene}",
                                                    f"collect.num_grasps={args.grasps}", *args.overrides])))
        tables = table_grasps_spec(built).simulator()
        started = time.perf_counter()
        rows = [row for table_id in range(args.tables) for row in tables.run_table(table_id)]
        per_grasp = (time.perf_counter() - started) / max(len(rows), 1)
        print(f"collection on {scene} tables: {args.tables} tables, {len(rows)} grasps, {per_grasp:.3f} s a grasp, "
              f"tables and views included ({100 * (per_grasp / alone - 1):+.0f} % against objects alone)")
    print(f"others' share of the machine while it ran: {100 * load.others_share():.0f} %")


def _time(owner: type, name: str, phase: str, spent: dict[str, float], counted: bool = False) -> None:
    """Add every call's seconds of `owner.name` to `spent[phase]` (`counted`: and the simulation steps its world took
    to `spent["steps"]`)."""
    original: Callable[..., Any] = getattr(owner, name)

    def timed(*args: Any, **kwargs: Any) -> Any:
        started, steps = time.perf_counter(), args[0].steps if counted else 0
        try:
            return original(*args, **kwargs)
        finally:
            spent[phase] += time.perf_counter() - started
            spent["steps"] += args[0].steps - steps if counted else 0

    setattr(owner, name, timed)


def _alone(scene: Any, grasps: int, stream: int) -> tuple[float, float]:
    """Seconds a trial of `scene`'s objects alone takes (five of the tables' objects), with the collection's protocol
    and sampler, and milliseconds a simulation step."""
    seconds, count, steps = 0.0, 0, 0
    for member in scene.members:
        with member.simulator() as simulator:
            started = time.perf_counter()
            count += len(list(simulator.run(list(range(grasps)), stream)))
            seconds += time.perf_counter() - started
            steps += simulator.world.steps
    return seconds / count, 1000 * seconds / steps


if __name__ == "__main__":
    main()

"""Object-set benchmark (issue 26): what a grasp costs in one collection of many objects against the same trials in
single-object runs. Feeds docs/benchmarks.md, "Object sets".

Each round collects OBJECTS of pybullet_data's training objects with --grasps grasps each, once as one set
(object=random_set object.indices=[...]) and once as one run per object (object=random object.index=I), both
in this process through the stages (graspexp.stages.run, which includes the checks, each object's preparation
and its surface file), with the same workers. Interpreter start-up is left out on both sides: the figure is the
collection's own cost. Rounds alternate the order; the best round of each is reported.

    python -m benchmarks.object_sets --objects 10 --grasps 20 --rounds 3
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from benchmarks.lab import Load, Timed, fastest, own_cpu_seconds, print_machine

COMMON = ["stage=collect", "tracking.enabled=false", "collect.progress=false", "render.enabled=false"]


def timed_runs(configs: list[list[str]], folder: Path) -> Timed:
    """Wall and CPU seconds of the collect stage of each config in turn (CPU including the pool's workers)."""
    from graspexp.config import compose
    from graspexp.stages import run

    wall, cpu = time.perf_counter(), own_cpu_seconds()
    for index, overrides in enumerate(configs):
        run(compose([*COMMON, *overrides]), folder / str(index))
    return Timed(time.perf_counter() - wall, own_cpu_seconds() - cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=10)
    parser.add_argument("--grasps", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--gripper", default="panda")
    args, extra = parser.parse_known_args()
    from graspexp.sim.objects.library import split_indices

    indices = split_indices("train")[:args.objects]
    shared = [f"gripper={args.gripper}", f"collect.num_grasps={args.grasps}", *extra]
    as_set = [[*shared, "object=random_set", f"object.indices=[{','.join(map(str, indices))}]"]]
    alone = [[*shared, "object=random", f"object.index={index}"] for index in indices]
    print_machine()
    load = Load()
    sets, singles = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(args.rounds):
            for name in (("set", "single") if round_ % 2 == 0 else ("single", "set")):
                folder = Path(tmp) / f"{name}-{round_}"
                (sets if name == "set" else singles).append(timed_runs(as_set if name == "set" else alone, folder))
    grasps = args.objects * args.grasps
    best_set, best_single = fastest(sets), fastest(singles)
    print(f"{args.objects} objects x {args.grasps} grasps, gripper={args.gripper} {' '.join(extra)}; best of "
          f"{args.rounds} rounds; others took {load.others_share():.0%} of the machine")
    print("| collection | wall s | CPU s | ms per grasp (wall) | ms per grasp (CPU) |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, timed in (("one set", best_set), (f"{args.objects} single-object runs", best_single)):
        print(f"| {name} | {timed.wall:.1f} | {timed.cpu:.1f} | {1000 * timed.wall / grasps:.1f} | "
              f"{1000 * timed.cpu / grasps:.1f} |")
    print(f"the set costs {best_set.wall / best_single.wall - 1:+.1%} wall and {best_set.cpu / best_single.cpu - 1:+.1%} "
          "CPU per grasp against the single runs")


if __name__ == "__main__":
    main()

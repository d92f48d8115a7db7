"""Where a 0.01 mm nudge grows: grasps re-run with chaos-sized nudges, the object's position in the hand compared
after each phase (approach, close, lift, hold): the largest distance from the first run to get there, the
un-nudged one where it does. A grasp that touches nothing before the close differs by the nudge
itself (about 0.03 mm); one whose spread is millimetres after the approach was pushed or brushed on the way in.
Feeds docs/results.md, "Where the flips start".

    python -m studies.divergence --gripper parallel_jaw --object duck \\
        --audit OUT/audit-parallel_jaw-duck/audit.parquet --controls 4 protocol.quiescent_hold=false

`--audit` takes the grasps that flipped at 0.01 mm in a `stage=audit` table (plus `--controls` that did not);
`--ids` names grasps instead. Further arguments are config overrides (those of the audited collection).
"""

from __future__ import annotations

import argparse
from functools import partial

import numpy as np
import pandas as pd
from benchmarks.lab import print_machine

from graspexp import scene
from graspexp.sim.audit import AuditSettings
from graspexp.sim.samplers import perturb
from graspexp.sim.simulator import COLLECT_STREAM, Simulator
from graspexp.sim.trial import run_trial
from graspexp.sim.world import World

PHASES = ("approach", "close", "lift", "hold")
NUDGE_KEY = 99  # an rng sub-key of its own (after the grasp id): nudges that neither robustness nor the audit draws


def record_position(world: World, positions: dict[str, list[np.ndarray]], phase: str) -> None:
    """The object's position in the hand (m, TCP frame) once `phase` has ended, added to that phase's list."""
    held = world.gripper.tcp_pose().inverse() * world.object.frame()
    positions[phase].append(np.asarray(held.position))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gripper", required=True)
    parser.add_argument("--object", required=True)
    parser.add_argument("--audit", help="a stage=audit table (audit.parquet): its grasps that flipped at 0.01 mm")
    parser.add_argument("--controls", type=int, default=0, help="and this many of its grasps that did not flip")
    parser.add_argument("--ids", type=int, nargs="*", default=[], help="grasp ids (of the collection stream)")
    parser.add_argument("--nudges", type=int, default=8, help="nudged runs per grasp (8)")
    args, overrides = parser.parse_known_args()
    ids = list(args.ids)
    if args.audit:
        table = pd.read_parquet(args.audit)
        flipped = table["flips_0.01mm"] > 0
        ids += table.loc[flipped, "grasp_id"].tolist() + table.loc[~flipped, "grasp_id"].head(args.controls).tolist()
    chaos = AuditSettings().levels[-1]  # the audit's 0.01 mm / 0.01 degree level
    grasp_scene = scene([f"gripper={args.gripper}", f"object={args.object}", *overrides])
    print_machine()
    print("\n| grasp | successes | spread after " + " | ".join(PHASES) + " (mm) |")
    print("|---|---|" + "---|" * len(PHASES))
    with Simulator(grasp_scene.spec) as simulator:
        world = simulator.world
        for grasp_id in ids:
            nominal = simulator.candidate(COLLECT_STREAM, grasp_id)
            outcomes, positions = [], {phase: [] for phase in PHASES}
            after = partial(record_position, world, positions)
            for k in range(args.nudges + 1):  # k = 0: the grasp itself
                rng = simulator.rng(COLLECT_STREAM, grasp_id, NUDGE_KEY, k)
                candidate = nominal if k == 0 else perturb(nominal, rng, chaos.position_std, chaos.rotation_std)
                outcomes.append(run_trial(world, candidate, grasp_scene.settings.protocol, after).outcome.value)
            spreads = [1000 * max(np.linalg.norm(p - positions[phase][0]) for p in positions[phase])
                       if len(positions[phase]) > 1 else float("nan") for phase in PHASES]
            print(f"| {grasp_id} | {outcomes.count('success')}/{len(outcomes)} | "
                  + " | ".join(f"{s:.2f}" for s in spreads) + " |", flush=True)


if __name__ == "__main__":
    main()

"""The protocol's two shortcuts against the full protocol (issue 15): `protocol.quiescent_hold` and
`protocol.free_space_approach`, alone and together, on the same fresh grasps of each combination.

Per combination it prints, for each variant, how many labels differ from the full protocol's, the mean
simulation steps per grasp and the wall and CPU time, then the combination's own 0.01 mm / 0.01 degree flip
rate (`graspexp.sim.audit.audit_grasps` on a seeded sample of the full run's usable grasps) and what the
grasps that disagree do when nudged that little under the full protocol: if they flip too, the shortcut
only moved a coin that chaos tosses anyway. A shortcut meets the rule where its disagreement is no larger
than that flip rate. Feeds docs/results.md, "Protocol shortcuts (issue 15)".

    python -m studies.protocol_shortcuts --grasps 40 --round 40 --combos two-cube   # a quick look
    python -m studies.protocol_shortcuts --round 500 --audit-grasps 100 \\
        --variants quiescent_hold,free_space_approach --out /tmp/shortcuts      # the figures in docs/results.md

The grasps go in rounds of `--round` over all combinations, each round's table cumulative, so a run stopped
early still covers every combination; with `--out` its chunks are kept there and a rerun resumes. Each variant
runs the collection path (`run_chunked` with `Simulator.run`, as `simulate_grasps` does, plus a count of each
grasp's simulation steps) in spawned worker processes into its own chunk folder. Spawned workers re-import this
module, so its top level imports only the standard library and benchmarks.lab.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import dataclass, field, replace
from datetime import datetime
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from benchmarks.lab import SEED_COMBOS, Load, Timed, combination, own_cpu_seconds, print_machine

if TYPE_CHECKING:
    import pandas as pd

    from graspexp.sim.simulator import SceneSpec, Simulator

VARIANTS = {"full": (False, False), "quiescent_hold": (True, False), "free_space_approach": (False, True),
            "both": (True, True)}
SHORTCUTS = [variant for variant in VARIANTS if variant != "full"]
CHAOS = (0.00001, 0.00017453)  # the audit's 0.01 mm / 0.01 degree level
LEVEL = f"{CHAOS[0] * 1000:g}mm"


def counted_task(simulator: Simulator, ids: list[int], stream: int) -> list[dict[str, Any]]:
    """`collect_task`'s rows with each grasp's simulation steps (robustness nudges off, so one trial each)."""
    rows = []
    before = simulator.world.steps
    for row in simulator.run(ids, stream):
        rows.append({**row, "steps": simulator.world.steps - before})
        before = simulator.world.steps
    return rows


def variant_spec(spec: SceneSpec, variant: str) -> SceneSpec:
    quiescent, free_space = VARIANTS[variant]
    return replace(spec, protocol=replace(spec.protocol, quiescent_hold=quiescent, free_space_approach=free_space))


def collect(spec: SceneSpec, ids: list[int], folder: Path, workers: int) -> tuple[pd.DataFrame, Timed]:
    """The rows of `ids` (those already in `folder` reused) and the time the new ones took."""
    from graspexp.execution.chunks import ChunkStore, fingerprint
    from graspexp.execution.driver import run_chunked
    from graspexp.execution.executors import ProcessExecutor
    from graspexp.sim.simulator import COLLECT_STREAM

    store = ChunkStore(folder, fingerprint(spec, f"collect:{COLLECT_STREAM}"))
    wall, cpu = time.perf_counter(), own_cpu_seconds()
    frame = run_chunked(spec, partial(counted_task, stream=COLLECT_STREAM), ids, store, ProcessExecutor(workers=workers))
    return frame.set_index("grasp_id"), Timed(time.perf_counter() - wall, own_cpu_seconds() - cpu)


def nudged(spec: SceneSpec, rows: pd.DataFrame, grasps: int, nudges: int, folder: Path, workers: int) -> pd.DataFrame:
    """The audit's table for a seeded sample of `grasps` of `rows`, nudged `nudges` times at 0.01 mm each."""
    from graspexp.execution.executors import ProcessExecutor
    from graspexp.sim.audit import AuditLevel, AuditSettings, audit_grasps

    settings = AuditSettings(grasps=grasps, perturbations=nudges, levels=(AuditLevel(*CHAOS),))
    return audit_grasps(spec, rows.reset_index(), settings, folder, ProcessExecutor(workers=workers)).set_index("grasp_id")


def flip_rate(table: pd.DataFrame) -> float:
    return float(table[f"flips_{LEVEL}"].sum() / max(1, table[f"judged_{LEVEL}"].sum()))


@dataclass
class Combination:
    """One combination's measurement so far: every variant's rows and time, the audit of a sample of the full
    protocol's usable grasps, and the 0.01 mm nudges of every grasp on which some variant disagrees."""

    name: str
    spec: SceneSpec
    frames: dict[str, pd.DataFrame] = field(default_factory=dict)
    variants: list[str] = field(default_factory=lambda: list(SHORTCUTS))
    times: dict[str, Timed] = field(init=False)
    audits: list[pd.DataFrame] = field(default_factory=list)
    suspects: list[pd.DataFrame] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.times = {variant: Timed(0.0, 0.0) for variant in ["full", *self.variants]}

    def differing(self, variant: str) -> pd.Index:
        full = self.frames["full"]
        return full.index[full["success"] != self.frames[variant].loc[full.index, "success"]]

    def extend(self, ids: list[int], new: list[int], args: argparse.Namespace, folder: Path, round_: int) -> None:
        """Collect every variant up to `ids`, audit a sample of the `new` ones and nudge the new suspects."""
        import pandas as pd

        from graspexp.dataset import usable_rows

        for variant in self.times:
            self.frames[variant], took = collect(variant_spec(self.spec, variant), ids, folder / variant, args.workers)
            self.times[variant] += took
        full = self.frames["full"]
        usable = usable_rows(full.loc[new].reset_index()).set_index("grasp_id")
        if len(usable):
            self.audits.append(nudged(self.spec, usable, args.audit_grasps, args.nudges,
                                      folder / "audit" / str(round_), args.workers))
        done = set().union(*(table.index for table in self.suspects)) if self.suspects else set()
        suspects = sorted(set().union(*(self.differing(v) for v in self.times)) - done)
        if suspects:
            self.suspects.append(nudged(self.spec, full.loc[suspects], len(suspects), args.disagree_nudges,
                                        folder / "suspects" / str(round_), args.workers))
        pd.concat(self.frames, names=["variant"]).to_csv(folder / "rows.csv")

    def report(self) -> list[str]:
        """The combination's table, as markdown lines, and one line per disagreeing grasp."""
        import pandas as pd

        full, grasps = self.frames["full"], len(self.frames["full"])
        chaos = pd.concat(self.audits) if self.audits else pd.DataFrame(columns=[f"flips_{LEVEL}", f"judged_{LEVEL}"])
        suspects = pd.concat(self.suspects) if self.suspects else None
        rate = flip_rate(chaos)
        lines = [(f"{self.name}: {grasps} grasps, success {full['success'].mean():.1%}; 0.01 mm flip rate {rate:.2%} "
                  f"({chaos[f'flips_{LEVEL}'].sum()} of {chaos[f'judged_{LEVEL}'].sum()} nudged runs of {len(chaos)} "
                  f"usable grasps)"),
                 ("| variant | labels differing | disagreement | within the flip rate | steps/grasp | steps saved | "
                  "wall s | CPU s | of the differing, flip at 0.01 mm | their flip rate |"),
                 "|---|---|---|---|---|---|---|---|---|---|"]
        full_steps = full["steps"].mean()
        for variant, frame in self.frames.items():
            differing = self.differing(variant)
            share = len(differing) / grasps
            rule, flipping, their_rate = ("", "", "") if variant == "full" else \
                ("yes" if share <= rate else "no", "-", "-")
            if len(differing) and suspects is not None:
                table = suspects.loc[differing]
                flipping = f"{(table[f'flips_{LEVEL}'] > 0).sum()} of {len(differing)}"
                their_rate = f"{flip_rate(table):.0%}"
            steps, took = frame["steps"].mean(), self.times[variant]
            lines.append(f"| {variant} | {len(differing)} | {share:.2%} | {rule} | {steps:.0f} | "
                         f"{1 - steps / full_steps:.1%} | {took.wall:.0f} | {took.cpu:.0f} | {flipping} | "
                         f"{their_rate} |")
        for variant in self.times:
            if len(differing := self.differing(variant)):
                changes = ", ".join(f"{i} {full.loc[i, 'outcome']} -> {self.frames[variant].loc[i, 'outcome']}"
                                    for i in differing)
                lines.append(f"  {variant}: {changes}")
        return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grasps", type=int, default=2000, help="fresh grasps per combination (2000)")
    parser.add_argument("--round", type=int, default=100, help="grasps per combination and round (100)")
    parser.add_argument("--first", type=int, default=10000,
                        help="the first collection-stream grasp id (10000: none the shortcuts were tuned on)")
    parser.add_argument("--combos", default=",".join(SEED_COMBOS), help="gripper-object combinations (all four)")
    parser.add_argument("--variants", default=",".join(SHORTCUTS),
                        help="the variants measured against the full protocol (all three)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (2)")
    parser.add_argument("--audit-grasps", type=int, default=20,
                        help="usable grasps per round the flip rate is measured on (20)")
    parser.add_argument("--nudges", type=int, default=3, help="0.01 mm nudges per audited grasp (3)")
    parser.add_argument("--disagree-nudges", type=int, default=6, help="0.01 mm nudges per disagreeing grasp (6)")
    parser.add_argument("--out", type=Path, help="keep the chunks here (and resume from them); default: a temp dir")
    args = parser.parse_args()
    print(f"{datetime.now():%Y-%m-%d %H:%M}")
    print_machine()
    load = Load()
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out or Path(tmp)
        combos = [Combination(name, combination(name).spec, variants=args.variants.split(","))
                  for name in args.combos.split(",")]
        ends = [*range(args.round, args.grasps, args.round), args.grasps]
        for round_, (start, end) in enumerate(zip([0, *ends], ends)):
            ids = list(range(args.first, args.first + end))
            for combo in combos:
                combo.extend(ids, ids[start:], args, folder / combo.name, round_)
                print(f"\n[{datetime.now():%H:%M}] after round {round_ + 1}", *combo.report(), sep="\n", flush=True)
    print(f"\nother processes took {load.others_share():.0%} of the machine's CPU time while this ran")


if __name__ == "__main__":
    main()

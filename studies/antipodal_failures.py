"""Where an antipodal collection fails: per grasp id, its pair's width, contact-axis tilt and approach angle, and
where the collision shape is first met along the contact axis from outside (`hull_off`, m short of each contact),
against the outcome. Feeds docs/samplers.md, "The antipodal on the collision hulls" (and, run on the sampler of
the visual mesh before issue #26, "Why the antipodal on the visual mesh did not raise ..."). The contacts are on
the hulls now, so `hull_off` is PyBullet's 1 mm margin unless another part of the object lies on the axis outside
a contact, in its finger's way; on the visual mesh it was how far the hulls stood off the contacts.

    python -m studies.antipodal_failures --run /work/scratch/samplers/runs/antipodal-two-duck two duck \\
        paths.outputs=/work/scratch/samplers/outputs

Each pair is re-drawn from the grasp's own stream (no trial is run); the collision shape is probed with PyBullet
ray tests along the contact axis, from 6 cm outside each contact, with the object at rest.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from graspexp import scene
from graspexp.sim.pose import Pose
from graspexp.sim.simulator import COLLECT_STREAM, Simulator

REACH = 0.06  # m outside a contact the probe starts
BINS = {"width": [0, 0.01, 0.03, 0.05, 0.07, 0.09, 0.2], "axis_tilt": [0, 0.3, 0.6, 1.0],
        "approach_polar": [0, 30, 50, 70, 91], "hull_off": [-1, 0.002, 0.005, 0.01, 0.1]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="the run directory of an antipodal collection")
    parser.add_argument("gripper")
    parser.add_argument("object")
    parser.add_argument("overrides", nargs="*", help="more overrides, as the collection had them")
    args = parser.parse_args()
    outcomes = pd.read_parquet(args.run / "dataset.parquet").set_index("grasp_id")
    spec = scene([f"gripper={args.gripper}", f"object={args.object}", "sampler=antipodal", *args.overrides]).spec
    rows = []
    with Simulator(spec) as simulator:
        sampler, draws = simulator.sampler, []
        pairs = sampler.pairs
        sampler.pairs = lambda rng: draws.append(pairs(rng)) or draws[-1]  # keep the draw the candidate came from
        simulator.world.reset(Pose((0.0, 0.0, 1.0)))  # the object at rest, the hand far above it
        client, body = simulator.world.client, simulator.world.object.body
        for grasp_id in outcomes.index:
            candidate = simulator.candidate(COLLECT_STREAM, int(grasp_id))
            first, second, axes, _ = draws[-1]
            aim = sampler.centre + np.asarray(candidate.offset)
            k = int(np.argmin(np.linalg.norm((first + second) / 2.0 - aim, axis=1)))
            starts = [first[k] - REACH * axes[k], second[k] + REACH * axes[k]]
            hits = client.rayTestBatch([p.tolist() for p in starts], [first[k].tolist(), second[k].tolist()])
            off = [REACH * (1.0 - hit[2]) if hit[0] == body else np.nan for hit in hits]
            rows.append({"grasp_id": grasp_id, "width": float(np.linalg.norm(second[k] - first[k])),
                         "axis_tilt": abs(float(axes[k][2])), "hull_off": max(off),
                         "approach_polar": float(np.degrees(np.arccos(-candidate.direction[2])))})
    table = pd.DataFrame(rows).set_index("grasp_id").join(outcomes[["success"]])
    for column, bins in BINS.items():
        print(table.groupby(pd.cut(table[column], bins), observed=True)["success"].agg(["mean", "count"]).to_string(),
              "\n")


if __name__ == "__main__":
    main()

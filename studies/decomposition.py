"""CoACD against PyBullet's V-HACD as the collision shape of an imported mesh (issue 16): which gives better
labels for its time.

Per mesh and method it prints the decomposition's time (no cache) and hull count, how far their surface stands
off the mesh's (mean and 95th percentile, mm), and, from a real
`python run.py stage=collect` of 250 grasps (seed 0), the success rate, the outcome mix and the agreement of
each grasp's label with the labels of a fine CoACD decomposition (threshold 0.03), the closest stand-in for the
mesh itself that PyBullet can simulate. Every method's collection starts from the rest the fine decomposition
settles in, so the same grasp id is the same grasp in the object frame for all of them. Feeds docs/results.md,
"CoACD or V-HACD".

    python -m studies.decomposition --out /tmp/decomposition

The collections are kept in `--out` and read, not run again, on a rerun.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from benchmarks.lab import print_machine, run_job

if TYPE_CHECKING:
    import numpy as np
    import trimesh

# name: (mesh, scale); the random objects at object=random's scale (0.5 x their URDF's 0.015)
MESHES = {"bunny": ("bunny.obj", 0.04), "random_1": ("random_urdfs/001/001.obj", 0.0075),
          "random_3": ("random_urdfs/003/003.obj", 0.0075)}
METHODS = {"coacd": ("coacd", {"threshold": 0.1}), "vhacd": ("vhacd", {}),
           "reference": ("coacd", {"threshold": 0.03})}  # the shipped options, and the fine reference


def surface_gap(mesh: trimesh.Trimesh, parts: list[tuple[np.ndarray, np.ndarray]], scale: float, points: int = 5000,
                seed: int = 0) -> tuple[float, float]:
    """How far the hulls' surface stands off the mesh's (mm): the mean and the 95th percentile of the distance
    from points sampled uniformly on the mesh to the nearest hull surface. Unlike a volume overlap it needs no
    inside test, which the self-intersecting meshes of pybullet_data's procedural objects fail."""
    import numpy as np
    import trimesh

    samples, _ = trimesh.sample.sample_surface(mesh, points, seed=seed)
    hulls = trimesh.util.concatenate([trimesh.Trimesh(vertices, faces).convex_hull for vertices, faces in parts])
    _, distance, _ = trimesh.proximity.closest_point(hulls, samples)
    return float(np.mean(distance) * scale * 1000), float(np.percentile(distance, 95) * scale * 1000)


def overrides(mesh: str, scale: float, method: str, options: Mapping[str, Any],
              rest: tuple[float, ...] | None) -> list[str]:
    """The overrides of a mesh object decomposed by `method`, resting as `rest` (None: as it settles)."""
    opts = "{" + ",".join(f"{k}:{v}" for k, v in options.items()) + "}" if options else "null"
    return ["object=mesh", f"object.mesh={mesh}", f"object.scale={scale}", f"object.decomposition={method}",
            f"object.decomposition_options={opts}",
            *([f"object.rest_rpy=[{','.join(f'{a:.9g}' for a in rest)}]"] if rest is not None else [])]


def main() -> None:
    import pandas as pd

    from graspexp import scene
    from graspexp.sim.assets import resolve_asset
    from graspexp.sim.meshes import convex_parts, read_mesh

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--gripper", default="two")
    parser.add_argument("--grasps", type=int, default=250)
    parser.add_argument("--meshes", nargs="*", default=list(MESHES))
    args = parser.parse_args()
    print_machine()
    rows = []
    for name in args.meshes:
        mesh_file, scale = MESHES[name]
        mesh = read_mesh(resolve_asset(mesh_file, "object.mesh", "mesh"), "object.mesh", mesh_file)
        rest = scene([f"gripper={args.gripper}", *overrides(mesh_file, scale, *METHODS["reference"], None),
                      f"paths.outputs={args.out / 'outputs'}"]).rest_rpy
        labels = {}
        for label, (method, options) in METHODS.items():
            start = time.perf_counter()
            parts = convex_parts(mesh, method, options)
            seconds = time.perf_counter() - start
            run_dir = args.out / f"{name}-{label}"
            if not (run_dir / "dataset.parquet").is_file():
                run_job(["stage=collect", f"gripper={args.gripper}",
                         *overrides(mesh_file, scale, method, options, rest), "seed=0",
                         f"collect.num_grasps={args.grasps}", "tracking.enabled=false", "collect.progress=false",
                         f"paths.outputs={args.out / 'outputs'}", f"hydra.run.dir={run_dir}"])
            data = pd.read_parquet(run_dir / "dataset.parquet").set_index("grasp_id")
            labels[label] = data
            shares = data["outcome"].value_counts(normalize=True)
            rows.append({"mesh": name, "method": label, "hulls": len(parts), "seconds": seconds,
                         "gap": surface_gap(mesh, parts, scale), "success": data["success"].mean(),
                         "unstable": shares.get("unstable", 0.0), "collision": shares.get("collision", 0.0)})
            print(rows[-1], flush=True)
        reference = labels["reference"]["success"]
        for row in rows:
            if row["mesh"] == name and row["method"] != "reference":
                own = labels[row["method"]]["success"]
                row["agreement"] = float((own == reference.loc[own.index]).mean())
    print("\n| mesh | method | hulls | decomposition s | surface gap mean / 95 % (mm) | success | unstable | "
          "collision | labels as the reference's |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        agreement = "" if r["method"] == "reference" else f"{r['agreement']:.1%}"
        print(f"| {r['mesh']} | {r['method']} | {r['hulls']} | {r['seconds']:.1f} | "
              f"{r['gap'][0]:.2f} / {r['gap'][1]:.2f} | {r['success']:.1%} | {r['unstable']:.1%} | "
              f"{r['collision']:.1%} | {agreement} |")


if __name__ == "__main__":
    main()

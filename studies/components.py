"""Every gripper on every object at the defaults, and the label audits. Feeds docs/results.md, "Success rates at the
defaults", "Label audits of the new grippers" and "Soft pads".

Each cell is a real `python run.py stage=collect ...` (250 grasps, seed 0, no tracking) into `--out`; an audit
is `python run.py stage=audit audit.dataset=<that cell's dataset>` with the default audit settings. A cell or
audit whose output already exists is read, not run again, so an interrupted table picks up where it stopped.

    python -m studies.components --out /tmp/components                       # the 5 x 9 table
    python -m studies.components --out /tmp/components --audit panda:cube wsg50:duck
    python -m studies.components --out /tmp/components --grippers panda --objects bunny \\
        --extra object.decomposition=vhacd --tag vhacd                        # one variant, its own cells

It prints the machine line first and one markdown table per kind at the end.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from benchmarks.lab import print_machine, run_job

GRIPPERS = ["two", "three", "panda", "wsg50", "parallel_jaw"]
OBJECTS = ["cube", "duck", "mug", "bunny", "random:0", "random:1", "random:2", "random:3", "random:4"]
OUTCOMES = ["success", "no_contact", "collision", "slipped", "dropped", "unstable", "few_contacts"]


def overrides(gripper: str, obj: str) -> list[str]:
    name, _, index = obj.partition(":")
    return [f"gripper={gripper}", f"object={name}", *([f"object.index={index}"] if index else [])]


def run(args: list[str], run_dir: Path) -> float:
    """One job of run.py into `run_dir`; its wall time (s). A failed job stops the table."""
    start = time.perf_counter()
    run_job([*args, "tracking.enabled=false", "collect.progress=false", f"hydra.run.dir={run_dir}"])
    return time.perf_counter() - start


def cell(out: Path, gripper: str, obj: str, extra: list[str], tag: str) -> dict:
    import pandas as pd

    run_dir = out / f"{gripper}-{obj.replace(':', '')}{tag}"
    dataset = run_dir / "dataset.parquet"
    seconds = None
    if not dataset.is_file():
        seconds = run(["stage=collect", *overrides(gripper, obj), *extra], run_dir)
    df = pd.read_parquet(dataset)
    shares = df["outcome"].value_counts(normalize=True)
    return {"gripper": gripper, "object": obj, "grasps": len(df), "success": float(df["success"].mean()),
            "seconds": seconds, **{o: float(shares.get(o, 0.0)) for o in OUTCOMES}, "dataset": str(dataset)}


def audit(out: Path, gripper: str, obj: str, extra: list[str], tag: str) -> dict:
    source = out / f"{gripper}-{obj.replace(':', '')}{tag}"
    run_dir = out / f"audit-{source.name}"
    metrics = run_dir / "metrics.json"
    if not metrics.is_file():
        cell(out, gripper, obj, extra, tag)
        run(["stage=audit", *overrides(gripper, obj), *extra, f"audit.dataset={source / 'dataset.parquet'}"],
            run_dir)
    return {"gripper": gripper, "object": obj, **json.loads(metrics.read_text())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder of the runs (kept: reruns read them)")
    parser.add_argument("--grippers", nargs="*", default=GRIPPERS)
    parser.add_argument("--objects", nargs="*", default=OBJECTS, help="names; random:N for object=random index N")
    parser.add_argument("--audit", nargs="*", default=[], metavar="GRIPPER:OBJECT", help="audit these cells only")
    parser.add_argument("--extra", nargs="*", default=[], help="more overrides for every job")
    parser.add_argument("--tag", default="", help="suffix of the run folders of a variant (with --extra)")
    args = parser.parse_args()
    print_machine()
    args.out.mkdir(parents=True, exist_ok=True)
    if args.audit:
        rows = [audit(args.out, *pair.split(":", 1), args.extra, args.tag) for pair in args.audit]
        print("\n| gripper | object | agreement | flips 1 mm / 1 deg | flips 0.01 mm | unstable 1 mm / 0.01 mm |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['gripper']} | {r['object']} | {r['audit/agreement']:.0%} | {r['audit/flip_rate_1mm']:.1%} | "
                  f"{r['audit/flip_rate_0.01mm']:.1%} | {r['audit/unstable_rate_1mm']:.1%} / "
                  f"{r['audit/unstable_rate_0.01mm']:.1%} |")
        return
    rows = {}
    for gripper in args.grippers:
        for obj in args.objects:
            rows[gripper, obj] = row = cell(args.out, gripper, obj, args.extra, args.tag)
            took = f"{row['seconds']:.0f} s" if row["seconds"] is not None else "read"
            print(f"{gripper:>12} {obj:>9}: success {row['success']:.1%} ({took}); "
                  + ", ".join(f"{o} {row[o]:.0%}" for o in OUTCOMES[1:] if row[o]), flush=True)
    print("\n| gripper | " + " | ".join(args.objects) + " |")
    print("|---|" + "---|" * len(args.objects))
    for gripper in args.grippers:
        print(f"| {gripper} | " + " | ".join(f"{rows[gripper, o]['success']:.0%}" for o in args.objects) + " |")


if __name__ == "__main__":
    main()

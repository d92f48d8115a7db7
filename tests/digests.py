"""Digests of small fixed datasets: a refactor or a speed change must leave every pose and label bit-identical.

`python tests/digests.py --write` records them (only when a change is meant to alter labels, and say so
in its commit); tests/test_digests.py collects the same configs and compares.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
DIGESTS = HERE / "data" / "dataset_digests.json"

# name -> overrides: the two configs issue 14 names, and one that runs robustness nudges and the shake.
CONFIGS = {
    "two-duck": ["gripper=two", "object=duck", "seed=3", "collect.num_grasps=60"],
    "three-cube": ["gripper=three", "object=cube", "seed=3", "collect.num_grasps=60"],
    "three-duck-shake": ["gripper=three", "object=duck", "seed=3", "collect.num_grasps=10", "collect.perturbations=2",
                         "protocol=shake"],
}
# The protocol's shortcuts explicitly off: the digests are of the full protocol, whatever the defaults become.
COMMON = ["stage=collect", "tracking.enabled=false", "executor.workers=1", "collect.progress=false",
          "protocol.quiescent_hold=false", "protocol.free_space_approach=false"]


def column_digest(values: pd.Series) -> str:
    """sha256 of a column's exact values: floats by their 8 bytes, everything else by its text."""
    if pd.api.types.is_float_dtype(values) or pd.api.types.is_integer_dtype(values) or \
            pd.api.types.is_bool_dtype(values):
        data = np.ascontiguousarray(values.to_numpy(dtype=np.float64)).tobytes()
    else:
        data = "\0".join(map(str, values.tolist())).encode()
    return hashlib.sha256(data).hexdigest()[:16]


def dataset_digests(frame: pd.DataFrame) -> dict[str, str]:
    return {column: column_digest(frame[column]) for column in sorted(frame.columns)}


def collect(name: str, run_dir: Path) -> pd.DataFrame:
    sys.path.insert(0, str(HERE))
    from conftest import compose_config
    from graspexp.stages import run

    run(compose_config([*CONFIGS[name], *COMMON]), run_dir)
    return pd.read_parquet(run_dir / "dataset.parquet")


if __name__ == "__main__" and "--write" in sys.argv:
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        found = {name: dataset_digests(collect(name, Path(folder) / name)) for name in CONFIGS}
    DIGESTS.write_text(json.dumps(found, indent=2, sort_keys=True) + "\n")
    print(f"wrote {DIGESTS}")

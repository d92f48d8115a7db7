"""The dataset contract between simulation and learning: column names, outcomes, usable rows, files.

Simulation writes rows with these columns; learning reads them. Both import this module and neither
imports the other, so a notebook that loads a dataset or a model never loads the simulator.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Any

from graspexp.core.errors import ConfigError
from graspexp.core.files import atomic_write

if TYPE_CHECKING:  # simulation workers import the names and outcomes here, and stay without pandas
    import pandas as pd

POSE_COLUMNS = ["rel_x", "rel_y", "rel_z", "roll", "pitch", "yaw"]  # the TCP in the object frame: m, rad
POSITION_COLUMNS = POSE_COLUMNS[:3]  # the TCP's position in the object frame (m)
QUATERNION_COLUMNS = ["qx", "qy", "qz", "qw"]  # the TCP orientation in the object frame (x, y, z, w)
MODEL_INPUT_COLUMNS = [*POSE_COLUMNS, *QUATERNION_COLUMNS]  # every dataset column a feature set may read
SURFACE_PREFIX = "surface_"  # columns a geometry model reads, computed from an object's surface (graspexp.learn.geometry)
FINAL_POSE_COLUMNS = ["final_x", "final_y", "final_z", "final_qx", "final_qy", "final_qz", "final_qw"]
REQUIRED_COLUMNS = [*POSE_COLUMNS, "grasp_id", "success"]
FAILURE_COLUMN = "failure"  # why a `failed` grasp was not run; present only in a dataset that holds one
# A parquet file's metadata key for the scene its rows were simulated in (gripper, object, sampler, protocol, sim as
# the run composed them), so a stage that reads the file can take its scene rather than the configured one.
SCENE_KEY = b"graspexp.scene"


class GraspOutcome(str, Enum):
    """What ended a trial. Only `success` is a successful grasp; `unstable` means the simulation
    misbehaved (NaN, an object flung, deep penetration) and says nothing about the grasp."""

    SUCCESS = "success"
    COLLISION = "collision"
    NO_CONTACT = "no_contact"
    SLIPPED = "slipped"
    DROPPED = "dropped"
    FEW_CONTACTS = "few_contacts"
    UNSTABLE = "unstable"
    FAILED = "failed"  # no trial ran (its worker died twice, its sampler found no candidate): nothing was measured

    @classmethod
    def unusable(cls) -> set[str]:
        """Outcomes that say nothing about the grasp: kept in datasets, left out of training."""
        return {cls.UNSTABLE.value, cls.FAILED.value}


def usable_rows(df: pd.DataFrame) -> pd.DataFrame:
    """Rows whose trial says something about the grasp (not unstable, not lost with a worker)."""
    if "outcome" not in df.columns:
        return df.reset_index(drop=True)
    return df[~df["outcome"].isin(GraspOutcome.unusable())].reset_index(drop=True)


def check_finite(df: pd.DataFrame, key: str, source: str) -> None:
    """A ConfigError naming the columns and rows unless every column a feature set may read holds finite numbers
    in every usable row: a random forest takes a NaN without a word, in training and in scoring. Unusable rows
    are never trained on or scored, and may hold NaN: an unstable trial's numbers may have blown up, a failed
    one measured nothing."""
    import numpy as np
    import pandas as pd

    rows = usable_rows(df)
    found = []
    for column in (name for name in MODEL_INPUT_COLUMNS if name in rows):
        ids = rows.loc[~np.isfinite(pd.to_numeric(rows[column], errors="coerce")), "grasp_id"].tolist()
        if ids:
            shown = ", ".join(str(i) for i in ids[:10]) + (f" and {len(ids) - 10} more" if len(ids) > 10 else "")
            found.append(f"{column} in the row{'s' if len(ids) > 1 else ''} of grasp_id {shown}")
    if found:
        raise ConfigError(key, f"{source} (not a finite number: {'; '.join(found)})",
                          "finite numbers in the feature columns of every usable row",
                          "fix or drop those rows; rows with outcome unstable or failed are neither trained on nor "
                          "scored and may hold NaN")


def load_dataset(path: str | Path, key: str = "train.dataset") -> pd.DataFrame:
    """A dataset file (parquet, or csv) with at least the pose columns, `grasp_id` and `success`."""
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise ConfigError(key, str(path), "an existing dataset.parquet or dataset.csv file")
    try:
        df = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except (OSError, ValueError) as error:  # what pyarrow and the csv parser raise for a damaged file
        raise ConfigError(key, str(path), "a readable dataset.parquet or dataset.csv file", str(error)) from error
    missing = [col for col in REQUIRED_COLUMNS if col not in df.columns]
    if missing:
        raise ConfigError(key, str(path), f"a dataset with the columns {REQUIRED_COLUMNS}; missing {missing}")
    return df


def write_dataset(df: pd.DataFrame, run_dir: Path, stem: str = "dataset",
                  scene: Mapping[str, Any] | None = None) -> Path:
    """Write `<stem>.parquet` (the one training reads, carrying `scene` in its metadata) and `<stem>.csv` (for
    people) into run_dir."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    def parquet(tmp: Path) -> None:
        table = pa.Table.from_pandas(df, preserve_index=False)
        if scene is not None:
            table = table.replace_schema_metadata({**(table.schema.metadata or {}), SCENE_KEY: json.dumps(scene)})
        pq.write_table(table, tmp)

    atomic_write(run_dir / f"{stem}.csv", lambda tmp: df.to_csv(tmp, index=False))
    return atomic_write(run_dir / f"{stem}.parquet", parquet)


def dataset_scene(path: str | Path, key: str = "train.dataset") -> dict[str, Any] | None:
    """The scene a parquet dataset carries (None for a CSV or a file written before datasets carried one)."""
    import pyarrow.parquet as pq

    if Path(path).suffix != ".parquet":
        return None
    try:
        metadata = pq.read_schema(path).metadata or {}
    except (OSError, ValueError) as error:  # what pyarrow raises for a damaged file
        raise ConfigError(key, str(path), "a readable dataset.parquet or dataset.csv file", str(error)) from error
    return json.loads(metadata[SCENE_KEY]) if SCENE_KEY in metadata else None

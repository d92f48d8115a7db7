"""What the train and evaluate stages read, checked: dataset files and their settings.

Shared by the stages and by validation, which checks the same inputs before anything runs.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from omegaconf import DictConfig

from graspexp.config import dataclass_from, plain, process_count
from graspexp.errors import ConfigError
from graspexp.evaluation import EvaluateSettings
from graspexp.simulator import POSE_COLUMNS
from graspexp.training import TrainSettings, labels_for, min_per_label, rarest_label_count, usable_rows

REQUIRED_COLUMNS = [*POSE_COLUMNS, "grasp_id", "success"]


def load_dataset(path: str | Path, key: str = "train.dataset") -> pd.DataFrame:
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


def check_trainable(dataset: pd.DataFrame, settings: TrainSettings, source: str) -> None:
    """Both labels, and enough of the rarer one for every split and fold to see it."""
    needed = min_per_label(settings)
    if rarest_label_count(dataset, settings) < needed:
        counts = labels_for(usable_rows(dataset), settings).value_counts()
        found = ", ".join(f"{int(n)} {'positives' if label else 'negatives'}" for label, n in counts.items())
        raise ConfigError("train.dataset", f"{source} ({found or 'no usable rows'})",
                          f"at least {needed} grasps of each label for train.cv_folds={settings.cv_folds}",
                          "collect more grasps (collect.num_grasps) or change the sampler so both outcomes occur")


def train_settings(cfg: DictConfig) -> TrainSettings:
    values = {k: v for k, v in plain(cfg.train).items() if k != "dataset"}
    values["n_jobs"] = process_count(values.get("n_jobs", 1))
    return dataclass_from(TrainSettings, values, "train")


def evaluate_settings(cfg: DictConfig) -> EvaluateSettings:
    return dataclass_from(EvaluateSettings, {k: v for k, v in plain(cfg.evaluate).items()
                                             if k not in ("num_grasps", "model")}, "evaluate")

"""graspexp entry point: `python run.py gripper=three object=duck` (see README)."""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from graspexp.errors import ConfigError
from graspexp.pipeline import run


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    try:
        metrics = run(cfg, Path(HydraConfig.get().runtime.output_dir))
    except ConfigError as error:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        logging.getLogger("graspexp").error("%s", error)
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    return metrics.get("eval/balanced_accuracy")


if __name__ == "__main__":
    main()

"""Saving and loading fitted models with skops, never raw pickle.

Loading accepts only types from the packages a graspexp model is built from; a file that asks for
anything else is refused rather than executed.
"""

from __future__ import annotations

from pathlib import Path

import skops.io as sio
from sklearn.pipeline import Pipeline

from graspexp.errors import ConfigError

TRUSTED_PREFIXES = ("sklearn.", "numpy.", "scipy.", "builtins.", "collections.", "graspexp.")


def save_model(model: Pipeline, path: Path) -> Path:
    sio.dump(model, path)
    return path


def load_model(path: str | Path) -> Pipeline:
    """Load a skops model file, after checking every type it needs against TRUSTED_PREFIXES."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("evaluate.model", str(path), "an existing .skops model file or an MLflow models:/ or runs:/ URI")
    try:
        untrusted = sio.get_untrusted_types(file=path)
    except Exception as error:  # a damaged or foreign file: skops raises many kinds
        raise ConfigError("evaluate.model", str(path), f"a readable skops model file ({error})") from error
    refused = [name for name in untrusted if not name.startswith(TRUSTED_PREFIXES)]
    if refused:
        raise ConfigError("evaluate.model", str(path), f"a model made only of trusted types; refused: {refused}")
    return sio.load(path, trusted=untrusted)

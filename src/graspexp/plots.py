"""Figures written as PNG artifacts. Matplotlib runs headless (Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from sklearn.metrics import ConfusionMatrixDisplay, confusion_matrix  # noqa: E402


def save_confusion_matrix(y_true: np.ndarray, y_pred: np.ndarray, title: str, path: Path) -> Path:
    matrix = confusion_matrix(np.asarray(y_true, bool), np.asarray(y_pred, bool), labels=[False, True])
    fig, ax = plt.subplots(figsize=(4, 4))
    ConfusionMatrixDisplay(matrix, display_labels=["fail", "success"]).plot(ax=ax, colorbar=False)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path

"""Matplotlib figures, headless (Agg) and written atomically: what the learning plots (graspexp.learn.plots) and the
pictures of trials (graspexp.sim.pictures) share. Take pyplot from here, so the backend is chosen before it loads."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from graspexp.core.files import atomic_write  # noqa: E402

__all__ = ["plt", "save_figure"]


def save_figure(fig: Figure, path: Path) -> Path:
    """Write `fig` to `path` at 100 dpi and close it, whether or not the write succeeds.

    A figure with a layout engine (the plots' `layout="constrained"`) is laid out here, once, and written without
    it: `savefig` would otherwise draw the whole figure an extra time, with rendering off, only to run that same
    layout, a third of the drawing's cost. The file is byte for byte `savefig`'s."""
    try:
        engine = fig.get_layout_engine()
        if engine is not None:
            engine.execute(fig)
            fig.set_layout_engine(None)
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100))
    finally:
        plt.close(fig)

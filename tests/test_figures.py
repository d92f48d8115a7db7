"""Figures as graspexp writes them (graspexp.core.figures): the same bytes as matplotlib's own savefig."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from graspexp.core.figures import plt, save_figure


def _figure(layout: str | None) -> plt.Figure:
    """Panels like the pictures' and plots': images at a fixed aspect, titles, a colorbar, a suptitle."""
    rng = np.random.default_rng(0)
    fig, axes = plt.subplots(2, 3, figsize=(8, 5), layout=layout)
    for number, ax in enumerate(axes.flat):
        image = ax.imshow(rng.random((30, 40)), cmap="RdYlGn")
        ax.set_title(f"panel {number}: a caption long enough to need room", fontsize=8)
    axes[0, 0].set_ylabel("a row's label")
    fig.colorbar(image, ax=axes[1].tolist(), shrink=0.8, label="success probability")
    fig.suptitle("a suptitle")
    return fig


@pytest.mark.slow
@pytest.mark.parametrize("layout", ["constrained", "compressed", None])
def test_a_saved_figure_is_byte_for_byte_what_savefig_writes(layout: str | None, tmp_path: Path) -> None:
    reference = _figure(layout)
    reference.savefig(tmp_path / "savefig.png", dpi=100)
    plt.close(reference)
    fig = _figure(layout)
    save_figure(fig, tmp_path / "saved.png")
    assert (tmp_path / "saved.png").read_bytes() == (tmp_path / "savefig.png").read_bytes()
    assert not plt.fignum_exists(fig.number)  # closed
    if layout is not None:  # and a test that could tell: without the layout, the panels would sit elsewhere
        bare = _figure(None)
        save_figure(bare, tmp_path / "bare.png")
        assert (tmp_path / "bare.png").read_bytes() != (tmp_path / "savefig.png").read_bytes()

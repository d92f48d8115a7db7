"""Figures as graspexp writes them (graspexp.core.figures): the same bytes as matplotlib's own savefig."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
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


def _curve() -> pd.DataFrame:
    """A learning curve of two models whose top-1 lines lie at the bottom of the panel (where a legend used to sit),
    the oracle's objects' line on top of the all-objects' one for the baseline."""
    rows = []
    for model, low in (("features=geometry", 0.05), ("pose-only baseline (features=rotation)", 0.1)):
        for count in (2, 10, 30):
            rows.append({"model": model, "training_objects": count, "top_1_success": low + count / 300,
                         "top_1_success_of_oracle": low + count / 300 if "baseline" in model else low + 0.2,
                         "roc_auc": 0.6 + count / 100, "base_rate": 0.08})
    return pd.DataFrame(rows)


def test_the_learning_curves_legend_covers_no_line_and_its_series_read_apart() -> None:
    from graspexp.learn.plots import learning_curve_figure

    fig = learning_curve_figure(_curve(), "a title")
    fig.canvas.draw()
    legend = fig.legends[0].get_window_extent()
    for ax in fig.axes:
        assert not legend.overlaps(ax.get_window_extent()), "the legend lies over a panel"
    top = fig.axes[0]
    lines = [line for line in top.get_lines() if line.get_label().startswith("features=")]
    every, oracle = (next(line for line in lines if line.get_label().endswith(end))
                     for end in ("all held-out objects", "the objects the oracle grasps"))
    assert every.get_linestyle() != oracle.get_linestyle() and every.get_marker() != oracle.get_marker()
    assert oracle.get_markerfacecolor() == "none" and oracle.get_markersize() > every.get_markersize()
    assert oracle.get_zorder() < every.get_zorder()  # a coinciding line is drawn beneath, its hollow marks around
    plt.close(fig)


def test_a_geometry_models_importance_reads_as_its_scalars_and_three_images() -> None:
    import pandas as pd

    from graspexp.learn.geometry import SurfaceFeatures
    from graspexp.learn.plots import grouped_importance

    names = SurfaceFeatures().names()
    table = pd.DataFrame({"feature": names, "importance_mean": np.linspace(0.0, 0.1, len(names)),
                          "importance_std": 0.01})
    grouped = grouped_importance(table)
    assert len(names) == 119 and len(grouped) == 14
    images = grouped[grouped["feature"].str.contains("cells")]
    assert len(images) == 3 and images["importance_mean"].sum() == pytest.approx(
        table.loc[table["feature"].str.match(r".*_\d+_\d+$"), "importance_mean"].sum())


def test_a_small_object_fills_a_good_part_of_its_trial_picture() -> None:
    from graspexp.sim.render import framing_camera

    for radius in (0.02, 0.05):
        obj = np.array([0.0, 0.0, radius])
        camera = framing_camera(obj + [0.0, 0.0, 0.01], obj, 30.0, 320, 240, radius)
        pixels, _ = camera.project(np.array([obj - [0.0, 0.0, radius], obj + [0.0, 0.0, radius]]))
        assert abs(pixels[0, 1] - pixels[1, 1]) / 240 > 0.25  # at 0.45 m, a 4 cm object was a tenth of the frame

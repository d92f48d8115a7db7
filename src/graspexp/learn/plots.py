"""Figures written as PNG artifacts, and films of trials. Matplotlib runs headless (Agg).

The scored frames plotted here are dataset rows with `label`, `predicted` and `predicted_probability`
(graspexp.evaluation.score_rows), from the held-out training folds or the fresh evaluation grasps. Pictures of
trials arrive as images and pixel coordinates: this module draws them and never renders a scene.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from sklearn.calibration import CalibrationDisplay  # noqa: E402
from sklearn.metrics import ConfusionMatrixDisplay, RocCurveDisplay, confusion_matrix  # noqa: E402

from graspexp.core.files import atomic_write  # noqa: E402
from graspexp.learn.features import approach_angles, approach_directions  # noqa: E402

CALIBRATION_BINS = 5  # quantile bins: about 20 of the default 100 fresh grasps each
POLAR_STEP_DEG = 15.0  # rings of the approach map
AZIMUTH_SECTORS = 8


def _title(ax: plt.Axes, title: str) -> None:
    ax.set_title(textwrap.fill(title, 48), fontsize=9)


def _save(fig: Figure, path: Path) -> Path:
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100))
    finally:
        plt.close(fig)


def save_confusion_matrix(y_true: np.ndarray, y_pred: np.ndarray, title: str, path: Path) -> Path:
    matrix = confusion_matrix(np.asarray(y_true, bool), np.asarray(y_pred, bool), labels=[False, True])
    fig, ax = plt.subplots(figsize=(4, 4), layout="constrained")
    ConfusionMatrixDisplay(matrix, display_labels=["fail", "success"]).plot(ax=ax, colorbar=False)
    _title(ax, title)
    return _save(fig, path)


def save_roc_curve(scored: pd.DataFrame, title: str, path: Path) -> Path:
    """ROC curve of the success probability, with the diagonal of guessing; needs both labels."""
    fig, ax = plt.subplots(figsize=(4.5, 4.5), layout="constrained")
    RocCurveDisplay.from_predictions(scored["label"].astype(bool), scored["predicted_probability"], pos_label=True,
                                     name="classifier", ax=ax, plot_chance_level=True)
    _title(ax, title)
    return _save(fig, path)


def save_calibration(scored: pd.DataFrame, title: str, path: Path) -> Path:
    """Reliability diagram (observed success rate per bin of predicted probability, against the diagonal)
    over a histogram of the predicted probabilities; needs both labels."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(4.5, 6), height_ratios=[3, 1], sharex=True,
                                   layout="constrained")
    CalibrationDisplay.from_predictions(scored["label"].astype(bool), scored["predicted_probability"], pos_label=True,
                                        n_bins=CALIBRATION_BINS, strategy="quantile", name="classifier", ax=top)
    _title(top, title)
    top.set_xlabel("")
    bottom.hist(scored["predicted_probability"], bins=10, range=(0, 1), color="grey")
    bottom.set_xlabel("predicted success probability")
    bottom.set_ylabel("grasps")
    return _save(fig, path)


def save_approach_map(scored: pd.DataFrame, rest_rpy: tuple[float, ...], title: str, path: Path) -> Path:
    """Where success lies over the hemisphere of approach directions (radius: polar angle from straight
    down in degrees, angle: the side the gripper comes from, both for the object resting in `rest_rpy`):
    the simulated success rate and the mean predicted probability per cell, the grasps as dots. Empty
    cells stay blank."""
    polar, azimuth = approach_angles(approach_directions(scored), rest_rpy)
    polar = np.degrees(polar)
    r_edges = np.arange(0.0, max(POLAR_STEP_DEG, float(polar.max(initial=0.0))) + POLAR_STEP_DEG, POLAR_STEP_DEG)
    theta_edges = np.linspace(-np.pi, np.pi, AZIMUTH_SECTORS + 1)
    ring = np.clip(np.digitize(polar, r_edges) - 1, 0, len(r_edges) - 2)
    sector = np.clip(np.digitize(azimuth, theta_edges) - 1, 0, AZIMUTH_SECTORS - 1)
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.8), subplot_kw={"projection": "polar"},
                             layout="constrained")
    panels = [("simulated success rate", scored["label"].astype(float)),
              ("mean predicted probability", scored["predicted_probability"].astype(float))]
    for ax, (name, values) in zip(axes, panels):
        cells = np.full((len(r_edges) - 1, AZIMUTH_SECTORS), np.nan)
        frame = pd.DataFrame({"ring": ring, "sector": sector, "value": values.to_numpy()})
        for (r, s), mean in frame.groupby(["ring", "sector"])["value"].mean().items():
            cells[r, s] = mean
        mesh = ax.pcolormesh(theta_edges, r_edges, np.ma.masked_invalid(cells), cmap="RdYlGn", vmin=0.0, vmax=1.0)
        ax.scatter(azimuth, polar, s=6, c="black", alpha=0.4)
        ax.set_ylim(0, r_edges[-1])
        ax.set_yticks(r_edges[1:])
        ax.tick_params(axis="y", labelsize=7)
        ax.set_title(name, fontsize=10)
    fig.colorbar(mesh, ax=axes, shrink=0.7, label="success")
    fig.suptitle(f"{title}: approach direction (polar angle in degrees)", fontsize=10)
    return _save(fig, path)


def save_importance(table: pd.DataFrame, title: str, path: Path) -> Path:
    """Permutation importance per feature (drop in ROC AUC when shuffled), bars with their std."""
    fig, ax = plt.subplots(figsize=(6, 0.3 * len(table) + 1.5), layout="constrained")
    order = table.iloc[::-1]
    ax.barh(order["feature"], order["importance_mean"].fillna(0.0), xerr=order["importance_std"].fillna(0.0),
            color="steelblue")
    ax.axvline(0.0, color="black", linewidth=0.8)
    ax.set_xlabel("drop in ROC AUC when shuffled")
    _title(ax, title if table["importance_mean"].notna().any() else f"{title} (one label only: no importance)")
    return _save(fig, path)


@dataclass(frozen=True)
class Picture:
    """One panel of a picture grid: an (h, w, 3) image, or None for a moment the trial never reached."""

    image: np.ndarray | None
    caption: str


def save_picture_grid(rows: Sequence[tuple[str, Sequence[Picture]]], title: str, path: Path) -> Path:
    """Rows of pictures, each row labelled on its left and each picture captioned above it."""
    columns = max(len(pictures) for _, pictures in rows)
    fig, axes = plt.subplots(len(rows), columns, figsize=(2.6 * columns + 0.4, 2.15 * len(rows) + 0.5),
                             squeeze=False, layout="constrained")
    for line, (label, pictures) in zip(axes, rows):
        for ax, picture in zip(line, [*pictures, *[None] * (columns - len(pictures))]):
            ax.set_xticks([])
            ax.set_yticks([])
            if picture is None:
                ax.set_axis_off()
                continue
            if picture.image is None:
                ax.text(0.5, 0.5, "not reached", ha="center", va="center", color="grey", transform=ax.transAxes)
            else:
                ax.imshow(picture.image)
            ax.set_title(picture.caption, fontsize=8)
        line[0].set_ylabel(textwrap.fill(label, 28), fontsize=8)
    fig.suptitle(textwrap.fill(title, 110), fontsize=10)
    return _save(fig, path)


class MarkedView(Protocol):
    """An object pictured from one side with grasps drawn onto it (graspexp.sim.render.GraspMarks is one): the
    `image` (h, w, 3), per grasp the pixel (column, row) of its `tcp` and of the `outer` end of its approach, and
    whether that end is `hidden` behind the object in this view."""

    image: np.ndarray
    tcp: np.ndarray
    outer: np.ndarray
    hidden: np.ndarray


def save_grasp_views(views: Sequence[MarkedView], label: np.ndarray, probability: np.ndarray, title: str,
                     path: Path) -> Path:
    """Where the grasps are around the object: one row coloured by the simulated label, one by the predicted
    success probability, a column per view. Each grasp is a spine from its TCP out along its approach, a dot
    where the hand came from; ends behind the object are drawn faint."""
    label, probability = np.asarray(label, bool), np.asarray(probability, float)
    cmap = plt.get_cmap("RdYlGn")
    fig, axes = plt.subplots(2, len(views), figsize=(3.6 * len(views) + 0.8, 5.8), squeeze=False,
                             layout="constrained")
    colourings = [("simulated label: green success, red failure", cmap(np.where(label, 0.95, 0.05))),
                  ("predicted success probability", cmap(probability))]
    for line, (name, colours) in zip(axes, colourings):
        for ax, view in zip(line, views):
            ax.imshow(view.image)
            for shown in (view.hidden, ~view.hidden):  # the faint ones first, under the others
                alpha = 0.25 if shown is view.hidden else 0.9
                spines = np.stack([view.tcp[shown], view.outer[shown]], axis=1)
                ax.add_collection(LineCollection(spines, colors=colours[shown], alpha=alpha * 0.7, linewidths=0.8))
                ax.scatter(view.outer[shown, 0], view.outer[shown, 1], s=12, c=colours[shown], alpha=alpha,
                           edgecolors="black", linewidths=0.3)
            ax.set_xlim(0, view.image.shape[1])
            ax.set_ylim(view.image.shape[0], 0)
            ax.set_axis_off()
        line[0].set_title(name, fontsize=9, loc="left")
    fig.colorbar(plt.cm.ScalarMappable(cmap=cmap, norm=matplotlib.colors.Normalize(0.0, 1.0)), ax=axes[1].tolist(),
                 shrink=0.8, label="success probability")
    fig.suptitle(textwrap.fill(f"{title}: {len(label)} grasps around the object, a spine from each TCP back along "
                               "its approach (faint: behind the object)", 90), fontsize=9)
    return _save(fig, path)


FILM_FORMATS = ("gif", "mp4")
CAPTION_HEIGHT = 18  # px: the band under each film frame that holds its caption


def save_film(frames: Sequence[np.ndarray], captions: Sequence[str], fps: float, path: Path) -> Path:
    """Frames (h, w, 3) with a caption band under each, as a GIF, or an MP4 (needs imageio's ffmpeg plugin),
    by the suffix of `path`; played at `fps` frames per second."""
    import imageio.v3 as iio
    from PIL import Image, ImageDraw

    captioned = []
    for frame, caption in zip(frames, captions):
        height, width = frame.shape[:2]
        image = Image.new("RGB", (width, height + CAPTION_HEIGHT), "white")
        image.paste(Image.fromarray(frame), (0, 0))
        ImageDraw.Draw(image).text((4, height + 3), caption, fill="black")
        captioned.append(np.asarray(image))
    options = {"duration": 1000.0 / fps, "loop": 0} if path.suffix == ".gif" else \
        {"plugin": "FFMPEG", "fps": fps, "codec": "libx264", "macro_block_size": 2}
    return atomic_write(path, lambda tmp: iio.imwrite(tmp, np.stack(captioned), **options))

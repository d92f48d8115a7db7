"""Figures of learning written as PNG artifacts (confusion matrices, ROC, calibration, approach maps, feature
importance), headless (graspexp.core.figures).

The scored frames plotted here are dataset rows with `label`, `predicted` and `predicted_probability`
(graspexp.evaluation.score_rows), from the held-out training folds or the fresh evaluation grasps. Pictures and
films of trials are graspexp.sim.pictures'.
"""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.calibration import CalibrationDisplay
from sklearn.metrics import ConfusionMatrixDisplay, RocCurveDisplay, confusion_matrix

from graspexp.core.figures import plt, save_figure
from graspexp.learn.features import approach_angles, approach_directions

CALIBRATION_BINS = 5  # quantile bins: about 20 of the default 100 fresh grasps each
POLAR_STEP_DEG = 15.0  # rings of the approach map
AZIMUTH_SECTORS = 8


def _title(ax: plt.Axes, title: str) -> None:
    ax.set_title(textwrap.fill(title, 48), fontsize=9)


def save_confusion_matrix(y_true: np.ndarray, y_pred: np.ndarray, title: str, path: Path) -> Path:
    matrix = confusion_matrix(np.asarray(y_true, bool), np.asarray(y_pred, bool), labels=[False, True])
    fig, ax = plt.subplots(figsize=(4, 4), layout="constrained")
    ConfusionMatrixDisplay(matrix, display_labels=["fail", "success"]).plot(ax=ax, colorbar=False)
    _title(ax, title)
    return save_figure(fig, path)


def save_roc_curve(scored: pd.DataFrame, title: str, path: Path) -> Path:
    """ROC curve of the success probability, with the diagonal of guessing; needs both labels."""
    fig, ax = plt.subplots(figsize=(4.5, 4.5), layout="constrained")
    RocCurveDisplay.from_predictions(scored["label"].astype(bool), scored["predicted_probability"], pos_label=True,
                                     name="classifier", ax=ax, plot_chance_level=True)
    _title(ax, title)
    return save_figure(fig, path)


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


CELL = re.compile(r"^(?P<image>.+)_\d+_\d+$")  # a cell of an image of features: <image>_<row>_<column>


def grouped_importance(table: pd.DataFrame) -> pd.DataFrame:
    """The importance table with each image's cells (a geometry model's occupancy images: 36 of them each) as one
    row, the sum of its cells' drops (their stds added in quadrature), named `<image> (N cells)`; other features as
    they are, largest first."""
    image = table["feature"].str.extract(CELL)["image"]
    if image.isna().all():
        return table
    cells = table[image.notna()].assign(image=image[image.notna()])
    groups = cells.groupby("image", sort=False).agg(
        importance_mean=("importance_mean", "sum"), importance_std=("importance_std", lambda std: float(np.sqrt((std ** 2).sum()))),
        count=("feature", "size")).reset_index()
    groups["feature"] = groups["image"] + " (" + groups["count"].astype(str) + " cells, summed)"
    grouped = pd.concat([table[image.isna()], groups[["feature", "importance_mean", "importance_std"]]],
                        ignore_index=True)
    return grouped.sort_values("importance_mean", ascending=False, ignore_index=True)


def save_importance(table: pd.DataFrame, title: str, path: Path) -> Path:
    """Permutation importance per feature (drop in ROC AUC when shuffled), bars with their std; an image's cells as
    one bar (grouped_importance: feature_importance.csv keeps every cell)."""
    table = grouped_importance(table)
    fig, ax = plt.subplots(figsize=(6, 0.3 * len(table) + 1.5), layout="constrained")
    order = table.iloc[::-1]
    ax.barh(order["feature"], order["importance_mean"].fillna(0.0), xerr=order["importance_std"].fillna(0.0),
            color="steelblue")
    ax.axvline(0.0, color="black", linewidth=0.8)
    ax.set_xlabel("drop in ROC AUC when shuffled")
    _title(ax, title if table["importance_mean"].notna().any() else f"{title} (one label only: no importance)")
    return save_figure(fig, path)


SERIES = {  # how each of a model's two top-1 series is drawn, so they read apart where they meet or coincide
    "top_1_success": dict(linestyle="-", marker="o", markersize=5, linewidth=1.8, label="all held-out objects"),
    "top_1_success_of_oracle": dict(linestyle=(0, (4, 2)), marker="s", markersize=9, markerfacecolor="none",
                                    linewidth=1.2, label="the objects the oracle grasps"),
}


def learning_curve_figure(curve: pd.DataFrame, title: str) -> plt.Figure:
    """Top-1 success (of all held-out objects, solid with filled dots, and of those the oracle grasps, dashed with
    hollow squares, drawn beneath, so a series that coincides with the other still shows) and ROC AUC against the
    number of training objects, one colour per model; the random pick's top-1 dotted; the legend below both panels,
    off every line and point."""
    fig, (top, auc) = plt.subplots(1, 2, figsize=(9, 4.2), layout="constrained")
    for number, (name, rows) in enumerate(curve.groupby("model", sort=False)):
        colour = f"C{number}"
        for column, z in (("top_1_success", 3), ("top_1_success_of_oracle", 2)):
            style = dict(SERIES[column])
            top.plot(rows["training_objects"], rows[column], color=colour, zorder=z,
                     **{**style, "label": f"{name}: {style['label']}"})
        auc.plot(rows["training_objects"], rows["roc_auc"], color=colour, marker="o", markersize=max(3, 8 - 3 * number),
                 zorder=3 + number, label=None)  # later models smaller, on top: a coinciding one still shows
    top.axhline(float(curve["base_rate"].iloc[0]), color="grey", linestyle=":", linewidth=1.5,
                label="random pick (all held-out objects)")
    for ax, label in ((top, "top-1 success"), (auc, "ROC AUC")):
        ax.set_xscale("log")
        ax.set_xticks(sorted(curve["training_objects"].unique()), map(str, sorted(curve["training_objects"].unique())))
        ax.minorticks_off()
        ax.set_xlabel("training objects")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    auc.set_title("colours as in the legend", fontsize=8)
    fig.legend(*top.get_legend_handles_labels(), loc="outside lower center", ncol=2, fontsize=7, frameon=False)
    fig.suptitle(textwrap.fill(title, 90), fontsize=9)
    return fig


def save_learning_curve(curve: pd.DataFrame, title: str, path: Path) -> Path:
    return save_figure(learning_curve_figure(curve, title), path)

"""Pictures and films of trials, from frames the renderer (graspexp.sim.render) made: grids of pictures, the grasps
drawn around their object, films as GIF or MP4. Drawn headless (graspexp.core.figures); nothing here renders or
steps a scene.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize

from graspexp.core.figures import plt, save_figure
from graspexp.core.files import atomic_write
from graspexp.sim.render import GraspMarks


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
    return save_figure(fig, path)


def save_grasp_views(views: Sequence[GraspMarks], label: np.ndarray, probability: np.ndarray, title: str,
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
    fig.colorbar(plt.cm.ScalarMappable(cmap=cmap, norm=Normalize(0.0, 1.0)), ax=axes[1].tolist(),
                 shrink=0.8, label="success probability")
    fig.suptitle(textwrap.fill(f"{title}: {len(label)} grasps around the object, a spine from each TCP back along "
                               "its approach (faint: behind the object)", 90), fontsize=9)
    return save_figure(fig, path)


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

"""What a camera could not see: the space behind the surface it saw, as GPD's unobserved volume.

A cloud from one view holds the near side of an object and nothing of its far side. A grasp whose finger closes on
the far side touches surface the cloud never showed, and the occupancy of the cloud alone says that space is empty.
Seen from each viewpoint, every direction either met the cloud (and what lies farther along it is hidden) or met
nothing (and the space is seen to be free). `Occlusion` answers that for any points, from the cloud and the
positions it was seen from alone (a real sensor's cloud and its pose will do): a z-buffer of the cloud's ranges on
each view's image plane, cells as wide as the cloud's own point spacing, each cell's range the nearest of its
3 x 3 neighbours' so that gaps between sparse points do not read as holes.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import minimum_filter
from scipy.spatial import cKDTree

BEHIND = 0.003  # m: a point this much farther along its ray than the surface seen there is hidden (noise, voxels)
CELL_SPACINGS = 1.5  # a z-buffer cell is this many of the cloud's median point spacings wide (at its median range)
MIN_SPACING = 1e-4  # m: the spacing taken for a cloud whose points mostly coincide (a sensor's repeated returns)


class _View:
    """One viewpoint's z-buffer of a cloud: its ranges binned by direction on the image plane facing the cloud."""

    def __init__(self, points: np.ndarray, eye: np.ndarray, spacing: float) -> None:
        self.eye = eye
        forward = points.mean(axis=0) - eye
        forward /= np.linalg.norm(forward)
        side = np.cross(forward, [0.0, 0.0, 1.0])
        if np.linalg.norm(side) < 1e-6:  # looking straight down or up
            side = np.cross(forward, [1.0, 0.0, 0.0])
        side /= np.linalg.norm(side)
        self.frame = np.stack([side, np.cross(forward, side), forward])
        x, y, ranges = self._projected(points)
        self.cell = CELL_SPACINGS * spacing / float(np.median(ranges))
        self.low = np.array([x.min(), y.min()]) - 2.0 * self.cell
        self.shape = (int((x.max() - self.low[0]) / self.cell) + 5, int((y.max() - self.low[1]) / self.cell) + 5)
        nearest = np.full(self.shape, np.inf)
        np.minimum.at(nearest, self._cells(x, y), ranges)
        self.nearest = minimum_filter(nearest, size=3, mode="constant", cval=np.inf)

    def _projected(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        local = (points - self.eye) @ self.frame.T
        depth = np.maximum(local[..., 2], 1e-9)  # a point behind the eye projects far off the buffer: free
        return local[..., 0] / depth, local[..., 1] / depth, np.linalg.norm(points - self.eye, axis=-1)

    def _cells(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.floor((x - self.low[0]) / self.cell).astype(int), np.floor((y - self.low[1]) / self.cell).astype(int)

    def hidden(self, points: np.ndarray) -> np.ndarray:
        x, y, ranges = self._projected(points)
        i, j = self._cells(np.clip(x, -1e6, 1e6), np.clip(y, -1e6, 1e6))
        inside = (i >= 0) & (i < self.shape[0]) & (j >= 0) & (j < self.shape[1])
        front = np.full(ranges.shape, np.inf)
        front[inside] = self.nearest[i[inside], j[inside]]
        return ranges > front + BEHIND


class Occlusion:
    """Which points of space the views of a cloud from `viewpoints` ((k, 3), the cloud's frame) left unseen: those
    behind the surface from every viewpoint."""

    def __init__(self, points: np.ndarray, viewpoints: np.ndarray) -> None:
        distances, _ = cKDTree(points).query(points, k=2)
        spacing = max(float(np.median(distances[:, 1])), MIN_SPACING)
        self.views = [_View(points, np.asarray(eye, float), spacing) for eye in viewpoints]

    def hidden(self, points: np.ndarray) -> np.ndarray:
        """A bool per point of `points` (..., 3): no viewpoint saw the space there."""
        hidden = np.ones(points.shape[:-1], dtype=bool)
        for view in self.views:
            hidden &= view.hidden(points)
        return hidden

    def rays(self, points: np.ndarray) -> np.ndarray:
        """(k, n, 3) unit directions from each viewpoint to `points` (n, 3)."""
        rays = points[None] - np.stack([view.eye for view in self.views])[:, None]
        return rays / np.maximum(np.linalg.norm(rays, axis=2, keepdims=True), 1e-12)

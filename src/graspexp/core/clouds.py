"""Point clouds as a depth camera gives them: thinned to a voxel grid, their normals estimated from neighbours.

Both the simulated camera (graspexp.sim.camera) and a researcher's own sensor cloud scored by `score_grasps`
(graspexp.learn.geometry) go through these, so a cloud is made the same way wherever it comes from.
"""

from __future__ import annotations

import numpy as np

NORMAL_NEIGHBOURS = 12  # points whose spread gives an estimated normal


def voxel_downsampled(points: np.ndarray, voxel: float, *extra: np.ndarray) -> tuple[np.ndarray, ...]:
    """One point per occupied cube of edge `voxel` (m): the mean of the points in it, with each `extra` per-point
    array's value at the cube's first point (in input order). `voxel` 0 keeps every point."""
    if voxel <= 0 or len(points) == 0:
        return (points, *extra)
    cells = np.floor(points / voxel).astype(np.int64)
    _, first, inverse, counts = np.unique(cells, axis=0, return_index=True, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    sums = np.zeros((len(first), 3))
    np.add.at(sums, inverse, points)
    order = np.argsort(first, kind="stable")  # the cubes in the order their first points came
    means = (sums / counts[:, None])[order]
    return (means, *(values[first[order]] for values in extra))


def estimated_normals(points: np.ndarray, towards: np.ndarray | None = None) -> np.ndarray:
    """Unit normals of a point cloud: each point's least-spread direction among its NORMAL_NEIGHBOURS nearest,
    turned to face `towards` ((n, 3) or (3,): where each point was seen from, a camera), or without it away from
    the cloud's centre (right for the convex and nearly convex objects one grasps)."""
    from sklearn.neighbors import NearestNeighbors

    neighbours_count = min(NORMAL_NEIGHBOURS, len(points))
    _, neighbours = NearestNeighbors(n_neighbors=neighbours_count).fit(points).kneighbors(points)
    local = points[neighbours] - points[neighbours].mean(axis=1, keepdims=True)
    normals = np.linalg.svd(local, full_matrices=False)[2][:, -1]
    facing = points - points.mean(axis=0) if towards is None else np.asarray(towards, float) - points
    normals[np.einsum("ij,ij->i", normals, np.broadcast_to(facing, points.shape)) < 0] *= -1.0
    return normals

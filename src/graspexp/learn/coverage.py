"""Coverage: how much of a reference set of successful grasps a sampler's successful grasps reach.

The BURG toolkit's definition: a reference grasp is covered when some sampled successful grasp lies within
`epsilon` of it, the distance between two TCP poses (in the object frame) being 1000 x their translation (m)
plus their rotation angle (degrees), so 1 mm counts as much as 1 degree. The default epsilon, 15, is a
grasp within 1.5 cm at the same angle, or within 1 cm and 5 degrees: about the size of a parallel jaw's pad
and of the wrist error at which a held grasp is still held (the audit's 1 mm / 1 degree nudges flip a few
percent of labels), so a covered reference grasp is one the sampler could have found by a small correction.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from graspexp.dataset import POSITION_COLUMNS, QUATERNION_COLUMNS

MM_PER_M = 1000.0  # 1 mm of translation weighs like 1 degree of rotation
EPSILON = 15.0  # mm-or-degrees within which a sampled grasp covers a reference grasp


def grasp_distances(a: pd.DataFrame, b: pd.DataFrame) -> np.ndarray:
    """(len(a), len(b)) distances between the TCP poses of two sets of rows: 1000 x translation (m) + rotation
    angle (deg)."""
    translation = np.linalg.norm(a[POSITION_COLUMNS].to_numpy()[:, None, :] - b[POSITION_COLUMNS].to_numpy()[None],
                                 axis=2)
    qa, qb = (frame[QUATERNION_COLUMNS].to_numpy() for frame in (a, b))
    qa = qa / np.linalg.norm(qa, axis=1, keepdims=True)
    qb = qb / np.linalg.norm(qb, axis=1, keepdims=True)
    angle = 2.0 * np.arccos(np.clip(np.abs(qa @ qb.T), 0.0, 1.0))  # q and -q are the same orientation
    return MM_PER_M * translation + np.degrees(angle)


def coverage(sampled: pd.DataFrame, reference: pd.DataFrame, epsilon: float = EPSILON) -> float:
    """The share of `reference`'s successful grasps within `epsilon` of one of `sampled`'s successful grasps
    (NaN when the reference holds none)."""
    targets = reference[reference["success"].astype(bool)]
    found = sampled[sampled["success"].astype(bool)]
    if targets.empty:
        return float("nan")
    if found.empty:
        return 0.0
    return float((grasp_distances(targets, found).min(axis=1) <= epsilon).mean())

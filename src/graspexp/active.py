"""Active sampling: spend a collection's grasp budget where the classifier is least sure.

Most random candidates are clear cases, and the boundary between holding and slipping is a thin shell
in pose space, so a random dataset spends most of its trials where the model learns little. Here the
first `initial` grasp ids are simulated as a random collection would; then each round fits the
classifier to the grasps so far, scores unsimulated candidates by their expected grasp poses (the
planner's knowledge before executing), and simulates the `batch` whose success probability is nearest
0.5. The candidates are one pool of ids after the initial ones, `candidates` per grasp left to choose,
each drawn from (seed, collect stream, id) like any grasp: the dataset is the same for any number of
workers, and a resumed collection makes the same choices and simulates only what is missing.

Evaluation's fresh grasps stay random, so its figures judge the model on the candidates a planner
will see. The train stage's held-out figures do not: they come from the chosen, harder grasps.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

log = logging.getLogger("graspexp")

SAMPLINGS = ("random", "active")


@dataclass(frozen=True)
class ActiveSampling:
    """`initial` random grasps, then rounds of `batch` chosen from `candidates` per grasp still to choose."""

    initial: int = 400
    batch: int = 200
    candidates: int = 10

    def pool(self, budget: int) -> list[int]:
        """The ids of the candidates rounds choose from: after the initial ones, none simulated yet."""
        return list(range(self.initial, self.initial + self.candidates * max(0, budget - self.initial)))


def collect_actively(
    settings: ActiveSampling,
    budget: int,
    simulate: Callable[[list[int]], pd.DataFrame],
    expected: pd.DataFrame,
    fit: Callable[[pd.DataFrame], Any],
) -> pd.DataFrame:
    """`budget` simulated grasps, with the round each was chosen in (0: the initial random ones).

    `simulate(ids)` returns the rows of those ids, `expected` holds the expected pose columns of the pool,
    and `fit(rows)` returns a model with `predict_proba`, or None when the rows cannot train one."""
    chosen = {grasp_id: 0 for grasp_id in range(min(settings.initial, budget))}
    remaining = expected.set_index("grasp_id", drop=False)
    rows = simulate(sorted(chosen))
    number = 0
    while len(chosen) < budget and len(remaining):
        number += 1
        take = min(settings.batch, budget - len(chosen))
        model = fit(rows)
        if model is None:  # one label only so far: nothing to be unsure about, take the next candidates
            log.warning("active round %d: the grasps so far have one label; choosing %d at random", number, take)
            picked = remaining.index[:take]
        else:
            doubt = np.abs(model.predict_proba(remaining)[:, 1] - 0.5)
            picked = remaining.index[np.argsort(doubt, kind="stable")[:take]]
        chosen.update(dict.fromkeys(picked.tolist(), number))
        remaining = remaining.drop(picked)
        new = simulate(sorted(picked.tolist()))
        rows = pd.concat([rows, new]).sort_values("grasp_id", ignore_index=True)
        log.info("active round %d: %d grasps, success rate of the chosen %.3f", number, len(rows),
                 float(new["success"].mean()))
    return rows.assign(active_round=rows["grasp_id"].map(chosen).astype(int))

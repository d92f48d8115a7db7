"""Active sampling: spend a collection's grasp budget where the classifier is least sure.

Most random candidates are clear cases, and the boundary between holding and slipping is a thin shell
in pose space, so a random dataset spends most of its trials where the model learns little. Here the
first `initial` grasp ids are simulated as a random collection would; then each round fits the
classifier to the grasps so far, scores a fresh pool of unsimulated candidates by their expected grasp
poses (what a planner knows before executing), and simulates the `batch` whose success probability is
nearest 0.5. Round r's pool is `batch * candidates` ids of its own, after the initial ones and earlier
rounds' pools, each drawn from (seed, collect stream, id) like any grasp: the dataset is the same for any
number of workers, a resumed collection makes the same choices and simulates only what is missing, and
a larger budget only adds rounds.

Evaluation's fresh grasps stay random, so its figures judge the model on the candidates a planner
will see. The train stage's held-out figures do not: they come from the chosen, harder grasps.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.pipeline import Pipeline

from graspexp.core.settings import Spec
from graspexp.dataset import usable_rows
from graspexp.learn.classifiers import TunableClassifier
from graspexp.learn.evaluation import single_threaded, success_probability
from graspexp.learn.training import TrainSettings, min_per_label, rarest_label_count, training_rows, tuned_params

log = logging.getLogger("graspexp")

SAMPLINGS = ("random", "active")


@dataclass(frozen=True)
class ActiveSampling:
    """`initial` random grasps, then rounds of `batch`, each chosen from `candidates` per grasp it takes."""

    initial: Annotated[int, Spec("random grasps (ids 0 to initial-1) before the first model", ge=1)] = 400
    batch: Annotated[int, Spec("grasps simulated per round: the candidates whose predicted success is nearest "
                               "0.5", ge=1)] = 200
    candidates: Annotated[int, Spec("candidates per grasp a round takes, scored by their expected poses", ge=1)] = 10

    def pool(self, number: int) -> list[int]:
        """The candidate ids of round `number` (from 1): ids no other round or the initial grasps use."""
        size = self.batch * self.candidates
        first = self.initial + (number - 1) * size
        return list(range(first, first + size))


def collect_actively(
    settings: ActiveSampling,
    budget: int,
    simulate: Callable[[list[int]], pd.DataFrame],
    expected: Callable[[list[int]], pd.DataFrame],
    fit: Callable[[pd.DataFrame], Any],
) -> pd.DataFrame:
    """`budget` simulated grasps, with the round each was chosen in (0: the initial random ones).

    `simulate(ids)` returns the rows of those ids, `expected(ids)` their expected pose columns, and
    `fit(rows)` a model with `predict_proba`, or None when the rows hold too few of a label to fit one."""
    rows = simulate(list(range(min(settings.initial, budget))))
    chosen = {int(grasp_id): 0 for grasp_id in rows["grasp_id"]}
    number = 0
    while len(chosen) < budget:
        number += 1
        take = min(settings.batch, budget - len(chosen))
        pool = expected(settings.pool(number))
        model = fit(rows)
        if model is None:  # nothing to be unsure about yet: take the pool's first candidates
            log.warning("active round %d: too few grasps of one label to fit a model; taking %d candidates "
                        "as they come", number, take)
            picked = pool["grasp_id"].to_numpy()[:take]
        else:
            doubt = np.abs(success_probability(model, pool) - 0.5)
            picked = pool["grasp_id"].to_numpy()[np.argsort(doubt, kind="stable")[:take]]
        chosen.update(dict.fromkeys(picked.tolist(), number))
        new = simulate(sorted(picked.tolist()))
        rows = pd.concat([rows, new]).sort_values("grasp_id", ignore_index=True)
        log.info("active round %d: %d grasps; %d of the %d chosen succeeded", number, len(rows),
                 int(new["success"].sum()), len(new))
    return rows.assign(active_round=rows["grasp_id"].map(chosen).astype(int))


class ChoosingModel:
    """The classifier active sampling chooses each round's grasps with: tuned by its grid once, on the first
    rows that can train it (the initial random grasps), as the train stage tunes a training part; then
    refitted with those parameters every round (a search per round costs minutes for boosting, more than the
    round's simulation). Called with the grasps so far; None while a label has too few usable rows to train on."""

    def __init__(self, tunable: TunableClassifier, settings: TrainSettings, seed: int) -> None:
        self.tunable, self.settings, self.seed = tunable, settings, seed
        self.params: dict[str, Any] | None = None

    @single_threaded
    def __call__(self, df: pd.DataFrame) -> Pipeline | None:
        if rarest_label_count(df, self.settings) < min_per_label(self.settings):
            return None
        data = usable_rows(df)
        if self.params is None:
            self.params = tuned_params(self.tunable, data, self.settings, self.seed)
        model = clone(self.tunable.pipeline).set_params(**self.params)
        return model.fit(*training_rows(data, self.settings, self.seed))

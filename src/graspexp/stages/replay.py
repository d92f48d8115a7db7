"""The replay stage: execute one stored grasp again, to watch it, and check that it ends as stored.

`python run.py stage=replay replay.dataset=PATH replay.grasp_id=N` runs grasp N in PyBullet's GUI with
`sim.gui=true`, else films it into `grasp_N.gif` (or `.mp4`) from a camera on the hand and the object. The
trial is deterministic: the replayed outcome must be the stored one, and another is a ReplayMismatch.

A dataset.parquet holds collected grasps, an evaluation.parquet fresh ones: each file's name says the seed
stream its ids come from. The scene (and seed) is the one the file carries, or that of the run directory it sits
in, so no other override is needed; a file with neither is replayed in the current config's scene, whose gripper
and object must be the rows'.
"""

from __future__ import annotations

import importlib.util
import logging
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from graspexp.core.errors import ConfigError
from graspexp.dataset import GraspOutcome, load_dataset
from graspexp.sim.pictures import save_film
from graspexp.sim.render import replay_grasp
from graspexp.sim.simulator import COLLECT_STREAM, EVALUATE_STREAM, SceneSpec, Simulator, result_row
from graspexp.stages.job import Job, Stage
from graspexp.stages.pictures import check_replayed, of_scene, scene_names
from graspexp.stages.scene import Scene, carried_scene
from graspexp.stages.settings import Settings

log = logging.getLogger("graspexp")

STREAMS = {"dataset": COLLECT_STREAM, "evaluation": EVALUATE_STREAM}  # a file's stem -> where its ids come from


@dataclass(frozen=True)
class StoredGrasp:
    """The grasp to replay: its stored row, the stream its id belongs to, the scene it was collected in."""

    row: dict[str, Any]
    stream: int
    spec: SceneSpec
    source: Path


def stored_grasp(settings: Settings) -> StoredGrasp:
    """The grasp `replay` names, found and checked before anything runs; every problem is one ConfigError."""
    r = settings.replay
    if r.dataset is None:
        raise ConfigError("replay.dataset", None, "a run's dataset.parquet or evaluation.parquet for stage=replay",
                          "e.g. replay.dataset=outputs/runs/<run>/dataset.parquet replay.grasp_id=0")
    source = Path(r.dataset)
    if source.stem not in STREAMS:
        raise ConfigError("replay.dataset", r.dataset, "a file named dataset.* (collected grasps) or evaluation.* "
                          "(fresh ones): the name says which grasps its ids are")
    dataset = load_dataset(source, "replay.dataset")
    if r.grasp_id is None:
        raise ConfigError("replay.grasp_id", None, f"a grasp_id of {source} (it holds {len(dataset)} grasps)")
    rows = dataset[dataset["grasp_id"] == r.grasp_id]
    if rows.empty:
        raise ConfigError("replay.grasp_id", r.grasp_id, f"a grasp_id of {source} (it holds "
                          f"{dataset['grasp_id'].min()} to {dataset['grasp_id'].max()}, {len(dataset)} grasps)")
    row = rows.iloc[0].to_dict()
    if row.get("outcome") == GraspOutcome.FAILED.value:
        raise ConfigError("replay.grasp_id", r.grasp_id, "a grasp whose trial ran (this one's worker died twice: "
                          "its outcome is failed, nothing to compare)")
    scene = _scene(settings, source)
    spec, names = scene.spec, scene.names
    if not of_scene(rows, names):
        raise ConfigError("replay.dataset", r.dataset, f"a dataset of gripper={names['gripper']} "
                          f"object={names['object']} (it holds {sorted(scene_names(rows))})",
                          "replay with the config it was collected with")
    if r.format == "mp4" and not settings.sim.gui and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise ConfigError("replay.format", "mp4", "gif, or mp4 with imageio's ffmpeg plugin installed",
                          "pip install imageio-ffmpeg")
    if settings.sim.gui and not os.environ.get("DISPLAY"):
        raise ConfigError("sim.gui", True, "false (a film), or a display to open the GUI on (DISPLAY is unset)")
    return StoredGrasp(row, STREAMS[source.stem], spec, source)


def _scene(settings: Settings, source: Path) -> Scene:
    """The scene (and seed) the dataset carries or its run directory holds (the GUI as asked now); else the
    current config's."""
    scene = carried_scene(str(source), "replay.dataset")
    if scene is None:
        return Scene(settings)
    try:
        run = Settings.from_config({**settings.config, **scene})
    except ConfigError as error:
        raise ConfigError("replay.dataset", str(source), f"a dataset whose scene this version of graspexp reads "
                          f"({error})") from error
    return Scene(replace(run, sim=replace(run.sim, gui=settings.sim.gui)))


def replay(job: Job) -> None:
    s = job.settings
    grasp = stored_grasp(s)
    grasp_id, stored = int(grasp.row["grasp_id"]), grasp.row["outcome"]
    with Simulator(grasp.spec) as simulator:
        if grasp.spec.physics.gui:  # the GUI paces the trial in real time
            again = {"grasp_id": grasp_id, **result_row(simulator.trial(simulator.candidate(grasp.stream, grasp_id)))}
            film = None
        else:
            every = max(1, round(1.0 / (s.replay.fps * grasp.spec.physics.time_step)))
            replayed = replay_grasp(simulator, grasp.stream, grasp_id, s.render.width, s.render.height, every)
            film = save_film([frame.rgb for frame in replayed.frames], replayed.captions,
                             1.0 / (every * grasp.spec.physics.time_step),
                             job.run_dir / f"grasp_{grasp_id}.{s.replay.format}")
            again = replayed.row
    scene = "its own scene" if carried_scene(str(grasp.source), "replay.dataset") else "the current config's scene"
    log.info("grasp %d of %s (%s): stored outcome %s, replayed %s%s", grasp_id, grasp.source, scene, stored,
             again["outcome"], f" -> {film}" if film else "")
    check_replayed(grasp.row, again, str(grasp.source))


STAGE = Stage("replay", replay, opens_run=False)

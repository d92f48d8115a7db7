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
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Annotated, Any

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.dataset import GraspOutcome, dataset_scene, load_dataset
from graspexp.sim.pictures import FILM_FORMATS, save_film
from graspexp.sim.render import replay_grasp
from graspexp.sim.simulator import COLLECT_STREAM, EVALUATE_STREAM, result_row
from graspexp.stages.job import Job
from graspexp.stages.pictures import check_replayed, of_scene, scene_names
from graspexp.stages.scene import Scene, carried_scene
from graspexp.stages.stage import STAGES, Input, Source, Stage

log = logging.getLogger("graspexp")

STREAMS = {"dataset": COLLECT_STREAM, "evaluation": EVALUATE_STREAM}  # a file's stem -> where its ids come from


@dataclass(frozen=True)
class ReplaySettings:
    """stage=replay: one stored grasp executed again, in the GUI (sim.gui=true) or filmed into grasp_<id>.gif."""

    dataset: Annotated[str | None, Spec("a run's dataset.parquet (collected grasps) or evaluation.parquet (fresh "
                                        "ones); the scene is that run's own",
                                        allowed="the path of a run's dataset.parquet or evaluation.parquet")] = None
    grasp_id: Annotated[int | None, Spec("the grasp to replay: its grasp_id in that file", ge=0,
                                         allowed="a grasp_id of replay.dataset")] = None
    format: Annotated[str, Spec("the film's format (mp4 needs imageio's ffmpeg plugin: pip install imageio-ffmpeg)",
                                choices=FILM_FORMATS)] = "gif"
    fps: Annotated[float, Spec("film frames per simulated second, played back in real time", gt=0, le=240)] = 15.0


@dataclass(frozen=True)
class StoredGrasp:
    """The grasp to replay: its stored row, the stream its id belongs to, the file it is stored in."""

    row: dict[str, Any]
    stream: int
    source: Path


def stored_grasp(scene: Scene) -> StoredGrasp:
    """The grasp `replay` names, found and checked before anything runs, in the job's scene (the file's own, taken
    with its seed: the stage's Source); every problem is one ConfigError."""
    settings = scene.settings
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
    names = scene.names
    if not of_scene(rows, names):
        raise ConfigError("replay.dataset", r.dataset, f"a dataset of gripper={names['gripper']} "
                          f"object={names['object']} (it holds {sorted(scene_names(rows))})",
                          "replay with the config it was collected with")
    if r.format == "mp4" and not settings.sim.gui and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise ConfigError("replay.format", "mp4", "gif, or mp4 with imageio's ffmpeg plugin installed",
                          "pip install imageio-ffmpeg")
    if settings.sim.gui and not os.environ.get("DISPLAY"):
        raise ConfigError("sim.gui", True, "false (a film), or a display to open the GUI on (DISPLAY is unset)")
    return StoredGrasp(row, STREAMS[source.stem], source)


def replay(job: Job) -> None:
    s = job.settings
    grasp = stored_grasp(job.scene)
    grasp_id, stored = int(grasp.row["grasp_id"]), grasp.row["outcome"]
    physics = job.spec.physics
    with job.scene.simulator() as simulator:
        if physics.gui:  # the GUI paces the trial in real time
            again = {"grasp_id": grasp_id, **result_row(simulator.trial(simulator.candidate(grasp.stream, grasp_id)))}
            film = None
        else:
            every = max(1, round(1.0 / (s.replay.fps * physics.time_step)))
            replayed = replay_grasp(simulator, grasp.stream, grasp_id, s.render.width, s.render.height, every)
            film = save_film([frame.rgb for frame in replayed.frames], replayed.captions,
                             1.0 / (every * physics.time_step),
                             job.run_dir / f"grasp_{grasp_id}.{s.replay.format}")
            again = replayed.row
    scene = "its own scene" if carried_scene(str(grasp.source), SOURCE) else "the current config's scene"
    log.info("grasp %d of %s (%s): stored outcome %s, replayed %s%s", grasp_id, grasp.source, scene, stored,
             again["outcome"], f" -> {film}" if film else "")
    check_replayed(grasp.row, again, str(grasp.source))


KEY = "replay.dataset"
SOURCE = Source(Input(KEY, "dataset.parquet", partial(load_dataset, key=KEY), "a dataset"),
                partial(dataset_scene, key=KEY), seed=True)
STAGE = STAGES.register("replay")(Stage(
    "replay", "executes replay.grasp_id of replay.dataset again, in the GUI or on film; its outcome must be the "
    "stored one", replay, sections={"replay": ReplaySettings}, writes=("grasp_<id>.gif",),
    check=lambda scene, run_dir, stages: stored_grasp(scene) and None,
    source=SOURCE, one_object=True, opens_run=False))

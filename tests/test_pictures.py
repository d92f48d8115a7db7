"""Pictures of trials on real PyBullet (TinyRenderer in DIRECT mode): a frame shows the object, a stored grasp
replays to its stored outcome, and the replay's bad inputs are one-line errors before anything runs."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from conftest import compose_config, spec_of, validate
from graspexp.core.errors import ConfigError, ReplayMismatch
from graspexp.sim.render import BACKDROP, FAR_AWAY, Camera, mark_grasps, render
from graspexp.sim.simulator import Simulator
from graspexp.stages import run

SCENE = ["debug=small", "sampler=hemisphere_wide", "gripper=two", "object=cube", "tracking.enabled=false"]


def test_a_rendered_frame_shows_the_object_where_the_camera_projects_it() -> None:
    with Simulator(spec_of(compose_config(SCENE))) as simulator:
        world = simulator.world
        world.reset(FAR_AWAY)
        camera = Camera.around(world.object_centre, 30.0, 40.0, 0.3, 160, 120)
        frame = render(world.client, camera)
        on_object = frame.body == world.object.body
        pixels, _ = camera.project(np.asarray([world.object_centre]))
        column, row = pixels[0].astype(int)
        assert frame.rgb.shape == (120, 160, 3)
        assert on_object.sum() > 100 and (~on_object).sum() > 100
        assert on_object[row, column]  # the object's centre projects onto the object
        contrast = np.abs(frame.rgb[on_object].mean(axis=0) - frame.rgb[~on_object].mean(axis=0)).max()
        assert contrast > 20, "the object's pixels look like the background's"


@pytest.fixture(scope="module")
def collected(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small collection in a run directory with its config beside it, as Hydra leaves one."""
    run_dir = tmp_path_factory.mktemp("collected")
    cfg = compose_config([*SCENE, "stage=collect", "collect.num_grasps=4"])
    run(cfg, run_dir)
    (run_dir / ".hydra").mkdir()
    OmegaConf.save({key: value for key, value in cfg.items() if key != "hydra"}, run_dir / ".hydra" / "config.yaml")
    return run_dir / "dataset.parquet"


def test_a_stored_grasp_replays_to_its_stored_outcome_on_film(collected: Path, tmp_path: Path) -> None:
    dataset = pd.read_parquet(collected)
    grasp = dataset[dataset["outcome"] == "success"].iloc[0] if dataset["success"].any() else dataset.iloc[0]
    # The current config is another scene (the defaults: three fingers, the duck): the run's own is replayed. A replay
    # logs nothing, so a tracking server that is not there (nothing listens on port 9 of this host) does not stop it.
    run(compose_config(["stage=replay", "tracking.uri=http://127.0.0.1:9", f"replay.dataset={collected}",
                        f"replay.grasp_id={grasp['grasp_id']}", "replay.fps=5"]), tmp_path)
    film = iio.imread(tmp_path / f"grasp_{grasp['grasp_id']}.gif", index=None)
    assert film.shape[0] > 3 and film.shape[1:3] == (240 + 18, 320)
    assert np.abs(film[0].astype(int) - film[-1].astype(int)).mean() > 1.0  # the hand moved


def test_a_replay_that_ends_otherwise_than_stored_is_an_error(collected: Path, tmp_path: Path) -> None:
    dataset = pd.read_parquet(collected)
    stored = dataset.iloc[0]
    tampered = tmp_path / "source"
    tampered.mkdir()
    (tampered / ".hydra").mkdir()
    (tampered / ".hydra" / "config.yaml").write_text((collected.parent / ".hydra" / "config.yaml").read_text())
    other = "collision" if stored["outcome"] != "collision" else "success"
    dataset.assign(outcome=dataset["outcome"].where(dataset["grasp_id"] != stored["grasp_id"], other)).to_parquet(
        tampered / "dataset.parquet")
    with pytest.raises(ReplayMismatch, match=f"ended {stored['outcome']} when executed again, but its row says "
                                             f"{other}"):
        run(compose_config(["stage=replay", "tracking.enabled=false", f"replay.dataset={tampered / 'dataset.parquet'}",
                            f"replay.grasp_id={stored['grasp_id']}", "replay.fps=2"]), tmp_path / "replay")


def _failed_and_foreign(folder: Path, collected: Path) -> tuple[Path, Path]:
    """A dataset whose grasp 0 was lost with its worker, and one of another object, neither in a run directory."""
    dataset = pd.read_parquet(collected)
    (folder / "failed").mkdir()
    (folder / "foreign").mkdir()
    failed = folder / "failed" / "dataset.parquet"
    dataset.assign(outcome=np.where(dataset["grasp_id"] == 0, "failed", dataset["outcome"])).to_parquet(failed)
    foreign = folder / "foreign" / "evaluation.parquet"
    dataset.assign(object="duck").to_parquet(foreign)
    return failed, foreign


@pytest.mark.parametrize(("overrides", "key", "says"), [
    ([], "replay.dataset", "a run's dataset.parquet or evaluation.parquet"),
    (["replay.dataset={tmp}/missing/dataset.parquet", "replay.grasp_id=0"], "replay.dataset", "an existing"),
    (["replay.dataset={tmp}/audit.parquet", "replay.grasp_id=0"], "replay.dataset", "a file named dataset.*"),
    (["replay.dataset={collected}"], "replay.grasp_id", "a grasp_id of"),
    (["replay.dataset={collected}", "replay.grasp_id=99"], "replay.grasp_id", "it holds 0 to 3, 4 grasps"),
    (["replay.dataset={failed}", "replay.grasp_id=0"], "replay.grasp_id", "its outcome is failed"),
    (["replay.dataset={foreign}", "replay.grasp_id=0"], "replay.dataset", "a dataset of gripper=two object=cube"),
    (["replay.dataset={collected}", "replay.grasp_id=0", "sim.gui=true"], "sim.gui", "DISPLAY is unset"),
])
def test_bad_replay_input_is_one_config_error_before_anything_runs(
        overrides: list[str], key: str, says: str, collected: Path, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    failed, foreign = _failed_and_foreign(tmp_path, collected)
    names = {"tmp": tmp_path, "collected": collected, "failed": failed, "foreign": foreign}
    cfg = compose_config([*SCENE, "stage=replay", *(override.format(**names) for override in overrides)])
    with pytest.raises(ConfigError) as error:
        validate(cfg, tmp_path / "run", ["replay"])
    assert error.value.key == key and says in str(error.value).splitlines()[0]
    assert not (tmp_path / "run" / "metrics.json").exists()


def test_the_grasp_views_draw_the_objects_mesh_where_the_grasps_are_projected() -> None:
    """Points on the object's surface mesh, placed as dataset rows place TCPs (object frame), land on the object
    in both views of grasps_3d_*.png: the picture is of the mesh the grasps were sampled around."""
    with Simulator(spec_of(compose_config([*SCENE[:2], "object=duck", "tracking.enabled=false"]))) as simulator:
        surface = simulator.world.object.kind.surface_mesh().sample(200, seed=0)
        upright = np.tile([0.0, 0.0, 0.0, 1.0], (len(surface), 1))
        for view in mark_grasps(simulator, surface, upright, 160, 120):
            column, row = np.clip(view.tcp, 0, [159, 119]).astype(int).T
            on_object = np.any(view.image[row, column] != BACKDROP, axis=1)
            assert on_object.mean() > 0.9
            assert (np.all(view.image == BACKDROP, axis=2)).mean() > 0.3  # and the backdrop is around it

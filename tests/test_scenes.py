"""A dataset and a model carry their scene: a stage that reads another run's file takes it, unless the command line
sets a different one, which is an error naming both (or, asked for on purpose, a warning); the run is named,
tagged and foldered after the scene it ran."""

from __future__ import annotations

import logging
from pathlib import Path

import mlflow
import pandas as pd
import pytest

from graspexp.core.errors import ConfigError
from graspexp.dataset import dataset_scene
from graspexp.learn.models import load_model, model_scene
from graspexp.stages import run


@pytest.fixture(scope="module")
def two_cube(tmp_path_factory: pytest.TempPathFactory, request: pytest.FixtureRequest) -> Path:
    """A finished PR2-on-cube run (the small config), whose dataset and model the tests read."""
    from conftest import SMALL, compose_config

    folder = tmp_path_factory.mktemp("two_cube")
    run(compose_config([*SMALL, "tracking.enabled=false"]), folder / "run")
    return folder / "run"


def test_the_files_a_run_writes_carry_its_scene(two_cube: Path) -> None:
    for scene in (dataset_scene(two_cube / "dataset.parquet"), dataset_scene(two_cube / "evaluation.parquet"),
                  model_scene(load_model(two_cube / "model.skops"))):
        assert scene["gripper"]["name"] == "two" and scene["object"]["name"] == "cube"
        assert scene["sampler"]["name"] == "hemisphere_wide" and scene["protocol"]["hold_duration"] == 0.5
        assert scene["seed"] == 0 and scene["sim"]["solver_iterations"] == 50


def _mlflow_run(tmp_path: Path) -> pd.Series:
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    return mlflow.search_runs(experiment_names=["graspexp"]).iloc[0]


def test_evaluating_another_runs_model_takes_its_scene_and_names_the_run_after_it(small_cfg, two_cube: Path,
                                                                                  tmp_path: Path) -> None:
    # The configured scene is the default three-finger hand on the duck; the command line sets neither.
    cfg = small_cfg("gripper=three", "object=duck", "stage=evaluate", f"evaluate.model={two_cube / 'model.skops'}")
    folder = tmp_path / "2026-01-01_00-00-00_three-duck"
    run(cfg, folder, chosen={"stage", "evaluate"})
    assert not folder.exists()
    moved = tmp_path / "2026-01-01_00-00-00_two-cube"
    evaluation = pd.read_parquet(moved / "evaluation.parquet")
    assert set(evaluation["gripper"]) == {"two"} and set(evaluation["object"]) == {"cube"}
    logged = _mlflow_run(tmp_path)
    assert logged["tags.gripper"] == "two" and logged["tags.object"] == "cube"
    assert logged["tags.mlflow.runName"].startswith("two-cube-hemisphere")


def test_training_on_another_runs_dataset_takes_its_scene(small_cfg, two_cube: Path, tmp_path: Path) -> None:
    cfg = small_cfg("gripper=three", "object=duck", "stage=train", f"train.dataset={two_cube / 'dataset.parquet'}")
    run(cfg, tmp_path / "run", chosen={"stage", "train"})
    assert model_scene(load_model(tmp_path / "run" / "model.skops"))["object"]["name"] == "cube"
    assert _mlflow_run(tmp_path)["tags.object"] == "cube"


def test_a_scene_the_command_line_sets_that_differs_is_an_error_naming_both(small_cfg, two_cube: Path,
                                                                             tmp_path: Path) -> None:
    cfg = small_cfg("object=duck", "stage=evaluate", f"evaluate.model={two_cube / 'model.skops'}")
    with pytest.raises(ConfigError) as raised:
        run(cfg, tmp_path / "run", chosen={"object", "stage", "evaluate"})
    message = str(raised.value)
    assert "object=cube" in message and "object=duck" in message and "evaluate.other_scene=true" in message
    assert not (tmp_path / "run" / "evaluation.parquet").exists()


def test_a_model_evaluated_on_a_new_object_on_purpose_says_so(small_cfg, two_cube: Path, tmp_path: Path,
                                                                caplog: pytest.LogCaptureFixture) -> None:
    cfg = small_cfg("object=duck", "stage=evaluate", "evaluate.other_scene=true",
                    f"evaluate.model={two_cube / 'model.skops'}")
    with caplog.at_level(logging.WARNING, logger="graspexp"):
        run(cfg, tmp_path / "run", chosen={"object", "stage", "evaluate"})
    assert any("on another scene on purpose" in record.message and "object=duck" in record.message
               for record in caplog.records)
    evaluation = pd.read_parquet(tmp_path / "run" / "evaluation.parquet")
    assert set(evaluation["gripper"]) == {"two"} and set(evaluation["object"]) == {"duck"}


def test_a_dataset_without_a_scene_is_taken_in_the_configured_one(small_cfg, two_cube: Path, tmp_path: Path,
                                                                   caplog: pytest.LogCaptureFixture) -> None:
    csv = tmp_path / "elsewhere" / "dataset.csv"  # a CSV copied out of its run: no metadata, no run config beside it
    csv.parent.mkdir()
    csv.write_text((two_cube / "dataset.csv").read_text())
    with caplog.at_level(logging.WARNING, logger="graspexp"):
        run(small_cfg("stage=train", f"train.dataset={csv}"), tmp_path / "run", chosen={"stage", "train"})
    assert any("carries no scene" in record.message for record in caplog.records)


def test_a_replay_is_foldered_after_the_grasps_scene(small_cfg, two_cube: Path, tmp_path: Path) -> None:
    cfg = small_cfg("gripper=three", "object=duck", "stage=replay", f"replay.dataset={two_cube / 'dataset.parquet'}",
                    "replay.grasp_id=0", "replay.fps=5")
    run(cfg, tmp_path / "2026-01-01_00-00-00_three-duck")
    assert (tmp_path / "2026-01-01_00-00-00_two-cube" / "grasp_0.gif").is_file()
    assert not (tmp_path / "2026-01-01_00-00-00_three-duck").exists()


@pytest.mark.slow
def test_an_mlflow_models_scene_is_judged_once_the_run_downloads_it_and_a_report_has_a_folder_of_its_own(small_cfg, tmp_path: Path) -> None:
    run(small_cfg(), tmp_path / "two_cube")  # tracked: its model is logged to the store
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    experiment = mlflow.get_experiment_by_name("graspexp").experiment_id
    uri = mlflow.search_logged_models(experiment_ids=[experiment], output_format="list")[0].model_uri
    with pytest.raises(ConfigError) as raised:
        run(small_cfg("object=duck", "stage=evaluate", f"evaluate.model={uri}"), tmp_path / "duck")
    assert "object=cube" in str(raised.value) and "object=duck" in str(raised.value)
    statuses = {r.data.tags["object"]: r.info.status for r in mlflow.MlflowClient().search_runs([experiment])}
    assert statuses == {"cube": "FINISHED", "duck": "FAILED"}  # inside the job's run, which says so
    run(small_cfg("stage=report"), tmp_path / "2026-01-01_00-00-00_two-cube")  # a report is of no scene
    assert (tmp_path / "2026-01-01_00-00-00_report" / "report.md").is_file()

"""Object sets: many objects in one collection, each member's rows those of a run of that object alone; held-out
estimates split by object; a member that cannot be prepared left out, not the set."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import trimesh

from conftest import compose_config, train_settings
from graspexp.core.errors import ConfigError
from graspexp.learn.training import _inner_folds, outer_splits
from graspexp.stages import run
from graspexp.stages.scene import Scene
from graspexp.stages.settings import Settings

TINY = ["debug=small", "sampler=hemisphere_wide", "gripper=two", "stage=collect", "collect.num_grasps=6", "tracking.enabled=false",
        "executor.workers=2"]


def test_a_members_rows_are_those_of_a_run_of_that_object_alone(tmp_path: Path) -> None:
    run(compose_config([*TINY, "object=random_set", "object.split=test", "object.limit=2"]), tmp_path / "set")
    rows = pd.read_parquet(tmp_path / "set" / "dataset.parquet")
    assert rows["object"].tolist() == ["random_0"] * 6 + ["random_10"] * 6  # collect.num_grasps per object
    run(compose_config([*TINY, "object=random", "object.index=10", "executor.workers=1"]), tmp_path / "alone")
    alone = pd.read_parquet(tmp_path / "alone" / "dataset.parquet")
    member = rows[rows["object"] == "random_10"].reset_index(drop=True)
    pd.testing.assert_frame_equal(member, alone)  # every column, every float bit for bit
    assert sorted(path.name for path in (tmp_path / "set" / "chunks").iterdir()) == ["collect-random_0",
                                                                                      "collect-random_10"]


def test_a_resumed_set_says_so_in_one_line_per_stage(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    outputs = tmp_path / "outputs"
    common = [*TINY, "object=random_set", "object.split=test", "object.limit=3", f"paths.outputs={outputs}",
              "collect.resume=true"]
    run(compose_config(common), outputs / "runs" / "first")
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="graspexp"):
        run(compose_config(common), outputs / "runs" / "second")
    lines = [record.getMessage() for record in caplog.records if record.getMessage().startswith("resum")]
    assert lines == [f"resume: 3 finished collect chunks of 3 of 3 objects taken from {outputs / 'runs' / 'first'}",
                     "resuming: 18 of 18 grasps already done in 3 objects' chunk folders"]


def test_the_random_split_is_pybullet_datas() -> None:
    def members(*overrides: str) -> list[str]:
        settings = Settings.from_config(compose_config(["object=random_set", *overrides]))
        return Scene(settings).library.names()

    train, test = members("object.split=train"), members("object.split=test")
    assert len(train) == 900 and len(test) == 100 and not set(train) & set(test)
    assert test[:3] == ["random_0", "random_10", "random_20"] and train[:2] == ["random_1", "random_2"]
    assert members("object.split=test", "object.indices=[5,10,990]") == ["random_10", "random_990"]
    assert len(members("object.limit=7")) == 7


@pytest.mark.parametrize("scheme", ["repeated_kfold", "splits"])
def test_held_out_parts_share_no_object_with_their_training_parts(scheme: str) -> None:
    rng = np.random.default_rng(0)
    data = pd.DataFrame({"object": np.repeat([f"o{i}" for i in range(8)], 20), "x": rng.normal(size=160)})
    y = rng.random(160) < 0.5
    settings = Settings.from_config(compose_config([f"train.scheme={scheme}"])).train
    pairs, per_pass = outer_splits(data, y, settings, seed=0)
    assert len(pairs) == (settings.outer_folds * settings.repeats if scheme == "repeated_kfold" else settings.splits)
    for train, test in pairs:
        assert not set(data["object"].iloc[train]) & set(data["object"].iloc[test])
    if scheme == "repeated_kfold":  # each pass holds every object out once
        for start in range(0, len(pairs), per_pass):
            assert sorted(i for _, test in pairs[start:start + per_pass] for i in test) == list(range(160))


def test_inner_folds_share_no_object_with_the_rows_they_tune_on() -> None:
    rows = pd.DataFrame({"object": np.repeat([f"random_{i}" for i in range(6)], 10), "grasp_id": np.arange(60)})
    y = np.tile([True, False], 30)
    settings = train_settings(compose_config(["train.cv_folds=3"]))
    folds = _inner_folds(rows, y, settings, seed=0)
    assert len(folds) == 3
    for train, test in folds:
        assert not set(rows["object"].iloc[train]) & set(rows["object"].iloc[test])
    with pytest.raises(ConfigError, match="train.cv_folds"):
        _inner_folds(rows.iloc[:20], y[:20], settings, seed=0)  # two objects for three folds


def test_a_member_that_cannot_be_prepared_is_left_out_with_a_warning(tmp_path: Path,
                                                                      caplog: pytest.LogCaptureFixture) -> None:
    folder = tmp_path / "meshes"
    folder.mkdir()
    for name in ("box_a", "box_b"):
        trimesh.creation.box(extents=(0.04, 0.05, 0.06)).export(folder / f"{name}.obj")
    (folder / "broken.stl").write_text("not a mesh")
    overrides = [*TINY, "object=mesh_folder", f"object.folder={folder}", "object.decomposition=hull",
                 f"paths.outputs={tmp_path}"]
    with caplog.at_level(logging.WARNING, logger="graspexp"):
        run(compose_config(overrides), tmp_path / "run")
    assert any("broken" in record.message and "left out" in record.message for record in caplog.records)
    assert set(pd.read_parquet(tmp_path / "run" / "dataset.parquet")["object"]) == {"box_a", "box_b"}
    (folder / "box_b.obj").unlink()
    (folder / "broken_too.ply").write_text("neither")
    with pytest.raises(ConfigError, match="2 of 3 cannot"):
        run(compose_config(overrides), tmp_path / "run2")


def test_an_object_set_runs_only_what_is_built_for_it(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="stage"):
        run(compose_config(["object=random_set", "object.limit=2", "stage=audit", "tracking.enabled=false"]),
            tmp_path / "run")
    with pytest.raises(ConfigError, match="features"):
        run(compose_config(["object=random_set", "object.limit=2", "stage=train", "features=grasp",
                            "tracking.enabled=false"]), tmp_path / "run")


@pytest.mark.slow
def test_a_model_of_training_objects_is_evaluated_on_objects_it_has_not_seen(tmp_path: Path) -> None:
    # debug=small's one worker: a set's rows on a pool are those of this process (the first test).
    small = ["debug=small", "sampler=hemisphere_wide", "gripper=two", "tracking.enabled=false", "evaluate.num_grasps=5",
             "classifier.grid=[{n_estimators:[10]}]", "train.outer_folds=2", "collect.num_grasps=12"]
    train_objects = ["object=random_set", "object.split=train", "object.indices=[4,5]"]
    run(compose_config([*small, *train_objects, "stage=collect"]), tmp_path / "train")
    run(compose_config([*small, "stage=train", f"train.dataset={tmp_path / 'train' / 'dataset.parquet'}"]),
        tmp_path / "model")
    model = tmp_path / "model" / "model.skops"
    held_out = ["object=random_set", "object.split=test", "object.indices=[40,50]"]
    metrics = run(compose_config([*small, *held_out, "stage=evaluate", f"evaluate.model={model}"]),
                  tmp_path / "eval", chosen={"object"})
    table = pd.read_csv(tmp_path / "eval" / "objects.csv")
    assert table["object"].tolist() == ["random_40", "random_50"] and (table["grasps"] <= 5).all()
    assert metrics["eval/objects"] == 2 and metrics["eval/top_1_success"] == pytest.approx(table["top_1_success"].mean())
    assert metrics["eval/base_rate"] == pytest.approx(table["base_rate"].mean())
    assert metrics["eval/oracle"] == pytest.approx(table["oracle"].mean())
    with pytest.raises(ConfigError, match="random_5"):  # an evaluation object it was trained on
        run(compose_config([*small, "object=random_set", "object.indices=[5,50]", "stage=evaluate",
                            f"evaluate.model={model}"]), tmp_path / "overlap", chosen={"object"})
    # One rule for a set and a single object it did not see: the duck is evaluated as the test set was (before, it
    # was refused with the scene-mismatch error of a model evaluated elsewhere by mistake).
    duck = run(compose_config([*small, "object=duck", "stage=evaluate", f"evaluate.model={model}"]), tmp_path / "duck",
               chosen={"object"})
    assert duck["eval/grasps"] > 0
    # A pose model of one object knows that object's frame alone: on another it is still refused.
    run(compose_config([*small, "object=duck", "stage=collect", "collect.num_grasps=40"]), tmp_path / "duck_grasps")
    run(compose_config([*small, "object=duck", "stage=train", f"train.dataset={tmp_path / 'duck_grasps' / 'dataset.parquet'}"]),
        tmp_path / "duck_model")
    with pytest.raises(ConfigError, match=r"(?s)evaluate\.model=.*object\.name 'duck' vs 'cube'.*evaluate\.other_scene=true"):
        run(compose_config([*small, "object=cube", "stage=evaluate",
                            f"evaluate.model={tmp_path / 'duck_model' / 'model.skops'}"]), tmp_path / "cube",
            chosen={"object"})


def test_an_evaluation_prepares_only_the_objects_it_evaluates(tmp_path: Path) -> None:
    # stage=evaluate with evaluate.objects simulates the evaluation's set alone: the job's own set (here the first
    # 300 training objects) is named, not built, settled or sampled.
    from graspexp.stages.checks import check
    from graspexp.stages.stage import stage_named

    cfg = compose_config(["object=random_set", "object.split=train", "object.limit=300", "features=geometry",
                          "sampler=antipodal", "stage=evaluate", "evaluate.objects={split: test, limit: 2}",
                          "tracking.enabled=false"])
    (tmp_path / "model.skops").write_bytes(b"")  # the run's own model, as a train stage would have left it
    scene = Scene(Settings.from_config(cfg))
    check(scene, tmp_path, [stage_named("evaluate")])
    assert [member.object.name for member in scene.evaluated.members] == ["random_0", "random_10"]
    assert "members" not in vars(scene) and "member_scenes" not in vars(scene)  # the 300 were never prepared

"""Every option file composes and builds; a bad name fails with the group, the name and the known names."""

from __future__ import annotations

import os

import pytest
from omegaconf import DictConfig

from conftest import compose_config, options, spec_of, train_settings, validate
from graspexp.core.errors import ConfigError
from graspexp.core.settings import cores, plain
from graspexp.dataset import MODEL_INPUT_COLUMNS, SURFACE_PREFIX
from graspexp.learn.features import input_columns
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.sim.pose import Pose
from graspexp.sim.registries import GRIPPERS, OBJECTS
from graspexp.sim.samplers import RestingSurface, build_sampler
from graspexp.sim.world import World
from graspexp.stages.scene import Scene
from graspexp.stages.settings import Settings

SETS = ("random_set", "presets", "mesh_folder")  # object options that are sets: tests/test_object_sets.py
ALONE = [option for option in options("object") if option not in ("mesh", *SETS)]  # mesh needs a file


@pytest.mark.slow
@pytest.mark.parametrize("gripper", options("gripper"))
@pytest.mark.parametrize("obj", ALONE)
def test_every_gripper_and_object_builds_a_world(gripper: str, obj: str) -> None:
    spec = spec_of(compose_config([f"gripper={gripper}", f"object={obj}"]))
    with World(spec.physics, OBJECTS.build(spec.object, cache_dir=spec.assets), GRIPPERS.build(spec.gripper, physics=spec.physics, cache_dir=spec.assets)) as world:
        tcp = Pose((0.0, 0.0, 0.4))
        world.reset(tcp)
        # The object rests on the ground, the TCP is where it was asked to be, every finger joint exists.
        ground = world.client.getClosestPoints(world.object.body, world.plane, 0.002)
        assert ground and min(point[8] for point in ground) > -0.002  # on it, not in it
        assert world.object_centre[2] > 0.005  # above the ground: the lego brick and the flat random objects are low
        assert world.gripper.tcp_pose().position == pytest.approx(tcp.position, abs=1e-6)
        assert not world.client.getContactPoints(world.gripper.body)


@pytest.mark.parametrize("sampler", options("sampler"))
def test_every_sampler_builds_and_samples_unit_directions(sampler: str) -> None:
    import numpy as np

    cfg = compose_config([f"sampler={sampler}"])
    obj = OBJECTS.build(cfg.object, cache_dir=cfg.paths.assets)  # a surface sampler takes the duck's surface, in its own frame here
    if sampler.startswith("view_"):  # the duck as a side camera sees it at rest
        built = Scene(Settings.from_config(compose_config([f"sampler={sampler}", "camera=side"]))).sampler
    else:
        built = build_sampler(plain(cfg.sampler), GRIPPERS.build(cfg.gripper, cache_dir=cfg.paths.assets).geometry,
                              lambda: RestingSurface.of(obj, sampler), lambda: None)
    candidate = built.sample(np.random.default_rng(0))
    assert np.linalg.norm(candidate.direction) == pytest.approx(1.0)
    assert candidate.direction[2] < 0  # approaches from above


@pytest.mark.slow
@pytest.mark.parametrize("classifier", options("classifier"))
@pytest.mark.parametrize("features", options("features"))
def test_every_classifier_builds_with_every_feature_set(classifier: str, features: str) -> None:
    cfg = compose_config([f"classifier={classifier}", f"features={features}"])
    select = FEATURES.build(cfg.features, hand=Scene(Settings.from_config(cfg)).gripper.geometry)
    assert all(column in MODEL_INPUT_COLUMNS or column.startswith(SURFACE_PREFIX) for column in input_columns(select))
    tunable = CLASSIFIERS.build(cfg.classifier, features=select, seed=0)
    assert tunable.grid and all(key.startswith("classifier__") for key in tunable.grid[0])
    assert tunable.pipeline.steps[0][1] is select and tunable.pipeline.steps[-1][0] == "classifier"


@pytest.mark.parametrize("classifier", options("classifier"))
def test_every_shipped_grid_passes_validation(classifier: str, tmp_path) -> None:
    # scikit-learn judges every value of params and grid; a typo in a YAML would fail here.
    validate(compose_config([f"classifier={classifier}"]), tmp_path, ("collect", "train", "evaluate"))


def test_the_best_preset_composes_the_symmetric_features_with_boosted_trees(tmp_path) -> None:
    cfg = compose_config(["experiment=best", "object=cube"])
    assert cfg.features.type == "symmetric" and cfg.features.symmetry == 4
    assert cfg.classifier.type == "hist_gradient_boosting" and cfg.collect.num_grasps == 2000
    assert cfg.train.scheme == "splits" and not cfg.train.balance and cfg.report.after_sweep
    validate(cfg, tmp_path, ("collect", "train", "evaluate"))  # its grid passes scikit-learn's checks


@pytest.mark.parametrize("group", ["protocol", "sim"])
def test_every_protocol_and_sim_option_composes(group: str) -> None:
    for option in options(group):
        spec = spec_of(compose_config([f"{group}={option}"]))
        assert spec.physics.time_step > 0 and spec.protocol.hold_duration > 0


def test_unknown_type_names_group_value_and_known_names() -> None:
    with pytest.raises(ConfigError) as error:
        GRIPPERS.build({"type": "four_finger"})
    message = str(error.value)
    assert "gripper.type" in message and "four_finger" in message and "urdf_gripper" in message


def test_unknown_classifier_parameter_is_named() -> None:
    cfg = compose_config(["+classifier.params.n_trees=5"])
    with pytest.raises(ConfigError, match="classifier.params"):
        CLASSIFIERS.build(cfg.classifier, features=["rel_x"], seed=0)


def test_unknown_protocol_key_is_named() -> None:
    with pytest.raises(ConfigError, match="protocol.hold_seconds"):
        spec_of(compose_config(["+protocol.hold_seconds=2"]))


def test_auto_process_counts_are_the_cores_this_process_may_use() -> None:
    cfg = compose_config([])
    assert cfg.executor.workers == cfg.train.n_jobs == "auto"  # the defaults use the machine
    assert 1 <= train_settings(cfg).processes == cores() <= (os.cpu_count() or 1)
    assert train_settings(compose_config(["train.n_jobs=1"])).n_jobs == 1


@pytest.mark.parametrize(("uri", "words"), [
    ("ftp://example.invalid/x", ["sqlite:///", "http(s)://", "postgresql"]),  # a scheme MLflow has no store for
    ("file:///tmp/mlruns", ["file store", "sqlite:///"]),  # MLflow's file store, which graspexp never uses
    ("outputs/mlruns", ["file store", "sqlite:///"]),  # a plain path is that file store too
    ("sqlite://", ["sqlite:///"]),  # an in-memory database: every connection a new, empty one
    ("sqlite:/outputs/mlflow.db", ["sqlite:///"]),
    ("http://", ["http(s)://"]),  # no host
    ("http://localhost:50oo", ["http(s)://"]),  # not a port
    ("postgresql:///mlflow", ["postgresql"]),
])
def test_a_tracking_uri_mlflow_cannot_open_is_one_line_naming_the_schemes(uri: str, words: list[str]) -> None:
    with pytest.raises(ConfigError) as error:
        Settings.from_config(compose_config([f"tracking.uri={uri}"]))
    line = str(error.value).splitlines()[0]
    assert line.startswith(f"tracking.uri={uri!r} is not valid: expected ")
    assert all(word in str(error.value) for word in words)


@pytest.mark.parametrize("uri", ["sqlite:///outputs/mlflow.db", "sqlite:////tmp/mlflow.db", "http://127.0.0.1:5000",
                                 "https://mlflow.example.org/", "postgresql+psycopg2://user:secret@db:5432/mlflow",
                                 "mysql://db/mlflow", "mssql+pyodbc://db/mlflow", "databricks",
                                 "databricks://profile"])
def test_every_scheme_mlflow_stores_runs_in_is_accepted(uri: str) -> None:
    assert Settings.from_config(compose_config([f"tracking.uri={uri}"])).tracking.uri == uri


@pytest.mark.parametrize(("overrides", "sampler"), [([], "hemisphere"), (["experiment=novel_objects"], "antipodal"),
                                                    (["sampler=surface_normal"], "surface_normal")])
def test_debug_small_makes_a_run_small_and_changes_nothing_studied(overrides: list[str], sampler: str) -> None:
    full, small = compose_config(overrides), compose_config([*overrides, "debug=small"])
    assert small.sampler == full.sampler and small.sampler.type == sampler
    def studied(cfg: DictConfig) -> tuple:  # a set's limit is how many of its objects: the run's size
        return cfg.gripper, {key: value for key, value in cfg.object.items() if key != "limit"}, cfg.features, \
            cfg.protocol.approach_speed

    assert studied(small) == studied(full)

    def grasps(cfg: DictConfig) -> int:  # in all: per object times objects
        return cfg.collect.num_grasps * (cfg.object.get("limit") or 1)

    assert grasps(small) < grasps(full) and small.protocol.hold_duration < full.protocol.hold_duration

"""The catalogue of bad input: every mistake is answered before anything runs, in one line (plus at
most a hint) that names the key, the bad value and what is allowed. Then the faults on the way out:
an unwritable run directory, a full disk, a tampered model file."""

from __future__ import annotations

import io
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import pytest
import skops.io as sio
import trimesh
import yaml
from sklearn.ensemble import RandomForestClassifier

from conftest import ROOT, SMALL, compose_config, tracking_overrides
from graspexp.core.errors import ConfigError, DiskFault
from graspexp.core.settings import cores
from graspexp.dataset import POSE_COLUMNS
from graspexp.learn.classifiers import random_forest
from graspexp.learn.models import TRUSTED_TYPES, load_model
from graspexp.stages import run
from graspexp.stages.settings import Settings

CORES = str(cores())

# (overrides, words the message must contain). `{name}` is a file from the `files` fixture.
CATALOGUE: list[tuple[list[str], list[str]]] = [
    (["seed=-1"], ["seed", "-1", ">= 0"]),
    # Known from the config before the first grasp (issue 38): folds against objects, limits against sets, labels.
    (["object=random_set", "object.limit=4", "train.outer_folds=5"], ["train.outer_folds", "=5", "at most the 4 objects"]),
    (["object=random_set", "object.split=test", "object.limit=400"],
     ["object.limit", "400", "at most the 100 objects of split test"]),
    (["collect.num_grasps=6"], ["collect.num_grasps", "6", "at least 10 grasps"]),
    # The key the user typed, not the one it was checked as.
    (["object=random_set", "object.limit=3", "train.outer_folds=2", "evaluate.objects={split: tst}"],
     ["evaluate.objects.split=", "'tst'", "'test'"]),
    (["object=random_set", "object.limit=3", "train.outer_folds=2", "evaluate.objects={splt: test}"],
     ["evaluate.objects.splt=", "did you mean split"]),
    (["evaluate.objects=duck"], ["evaluate.objects=", "'duck'", "e.g. {split: test"]),
    # A camera's mistakes (issue 39): what a planner reads of a camera there is not, the camera's own keys.
    (["features=geometry", "features.source=view"], ["features.source", "view", "camera=none sees nothing",
                                                      "camera=side"]),
    (["sampler=view_antipodal", "gripper=panda"], ["camera=", "'none'", "a depth camera", "sampler=view_antipodal"]),
    (["camera=side", "camera.noise=dexx"], ["camera.noise", "dexx", "none", "gaussian", "dex"]),
    (["camera=side", "camera.distance=0.05"], ["camera.distance", "0.05", "camera.near"]),
    # A table's mistakes (issue 40): what declutter needs, a table larger than its set.
    (["stage=declutter", "declutter.planners=[random]", "camera=side", "sampler=view_antipodal", "gripper=panda"],
     ["scene", "single", "scene=pile or scene=packed"]),
    (["stage=declutter", "declutter.planners=[random]", "scene=packed", "sampler=view_antipodal", "gripper=panda"],
     ["camera", "none", "a depth camera"]),
    (["stage=declutter", "declutter.planners=[random]", "scene=pile", "camera=side", "gripper=panda"],
     ["sampler", "hemisphere", "view_antipodal"]),
    (["stage=declutter", "declutter.planners=[random]", "scene=packed", "camera=side", "sampler=view_antipodal",
      "gripper=panda", "object=random_set", "object.limit=4"], ["scene.objects", "5", "at most 4"]),
    (["stage=declutter", "declutter.planners=[random,best]", "scene=packed", "camera=side", "sampler=view_antipodal",
      "gripper=panda", "object=random_set"], ["declutter.planners", "best", "model, random, highest"]),
    (["stage=declutter", "scene=packed", "camera=side", "sampler=view_antipodal", "gripper=panda",
      "object=random_set"], ["declutter.model", "model.skops", "declutter.planners"]),
    (["stage=declutter", "scene=packed", "scene.objects=0"], ["scene.objects", "=0", ">= 1"]),
    (["stage=declutter", "declutter.planners=[random]", "scene=packed", "camera=side", "camera.workspace=0.2",
      "sampler=view_antipodal", "gripper=panda", "object=random_set"], ["camera.workspace", "0.2", "scene.workspace"]),
    # A collection on tables (issue 40): a table, seen, features of its view, a set large enough.
    (["collect.tables=2", "gripper=panda"], ["scene", "single", "collect.tables", "scene=pile or scene=packed"]),
    (["collect.tables=2", "scene=packed", "camera=side", "sampler=view_antipodal", "gripper=panda",
      "object=random_set", "features=geometry"], ["features.source", "surface", "view for collect.tables"]),
    (["collect.tables=2", "scene=packed", "camera=side", "sampler=view_antipodal", "gripper=panda",
      "object=random_set", "object.limit=4"], ["scene.objects", "5", "at most 4", "widen the object set"]),
    (["seed=abc"], ["seed", "'abc'", "an integer"]),
    (["stage=deploy"], ["stage", "deploy", "collect", "evaluate"]),
    (["collect.num_grasps=abc"], ["collect.num_grasps", "'abc'", "an integer"]),
    (["collect.num_grasps=0"], ["collect.num_grasps", "=0", ">= 1"]),
    (["collect.num_grasps=-5"], ["collect.num_grasps", "-5", ">= 1"]),
    (["collect.num_grasps=2.5"], ["collect.num_grasps", "2.5", "an integer"]),
    (["executor.workers=0"], ["executor.workers", "=0", "'auto'", CORES]),
    (["executor.workers=1000"], ["executor.workers", "1000", "cores", CORES]),
    (["executor.workers=many"], ["executor.workers", "'many'", "'auto'"]),
    (["collect.progress=maybe"], ["collect.progress", "'maybe'", "true or false"]),
    (["collect.resume=/no/such/run"], ["collect.resume", "/no/such/run", "run directory"]),
    (["evaluate.num_grasps=0"], ["evaluate.num_grasps", "=0", ">= 1"]),
    (["tracking.enabled=perhaps"], ["tracking.enabled", "'perhaps'", "true or false"]),
    (["train.splits=0"], ["train.splits", "=0", ">= 1"]),
    (["train.test_size=1.5"], ["train.test_size", "1.5", "> 0 and < 1"]),
    (["train.test_size=0"], ["train.test_size", "=0", "> 0"]),
    (["train.cv_folds=1"], ["train.cv_folds", "=1", ">= 2"]),
    (["train.tuning=bagging"], ["train.tuning", "'bagging'", "auto, cv, oob"]),
    (["train.tuning=oob", "classifier=svm", "classifier.grid=[{C:[1.0]}]"],
     ["train.tuning", "'oob'", "bags", "random_forest"]),
    (["train.tuning=oob", "+classifier.params.bootstrap=false"], ["train.tuning", "'oob'", "bootstrap"]),
    (["train.n_jobs=0"], ["train.n_jobs", "=0", "'auto'", CORES]),
    (["train.n_jobs=many"], ["train.n_jobs", "'many'", "'auto'"]),
    (["train.balance=sometimes"], ["train.balance", "'sometimes'", "true or false"]),
    # Wrong-typed values, whatever the key: one line naming it (the schema's fields take any value; the settings
    # judge it).
    (["protocol.quiescent_hold=maybe"], ["protocol.quiescent_hold", "'maybe'", "true or false"]),
    (["classifier.grid=5"], ["classifier.grid", "=5", "a mapping of parameter names to lists"]),
    (["classifier.grid=[{max_depth:5}]"], ["classifier.grid", "max_depth", "lists of candidates"]),
    (["gripper.tcp_xyz=3"], ["gripper.tcp_xyz", "=3", "a list of 3 numbers"]),
    (["object.symmetry=two"], ["object.symmetry", "'two'", "an integer"]),
    (["train.target=robustness"], ["train.target", "'robustness'", "success, robust"]),
    (["+train.folds=5"], ["train.folds", "5", "cv_folds"]),
    (["sim.time_step=0"], ["sim.time_step", "=0", "> 0"]),
    (["sim.time_step=-0.01"], ["sim.time_step", "-0.01", "> 0"]),
    (["sim.solver_iterations=0"], ["sim.solver_iterations", "=0", ">= 1"]),
    (["sim.solver_iterations=10.5"], ["sim.solver_iterations", "10.5", "an integer"]),
    (["sim.gravity=9.81"], ["sim.gravity", "9.81", "< 0"]),
    (["sim.gui=sometimes"], ["sim.gui", "'sometimes'", "true or false"]),
    (["+sim.substeps=4"], ["sim.substeps", "4", "time_step"]),
    (["protocol.hold_duration=0.001"], ["protocol.hold_duration", "0.001", ">= sim.time_step"]),
    (["protocol.hold_duration=0"], ["protocol.hold_duration", "=0", ">= sim.time_step"]),
    (["protocol.close_duration=abc"], ["protocol.close_duration", "'abc'", "a number"]),
    (["protocol.check_interval=0"], ["protocol.check_interval", "=0", "sim.time_step"]),
    (["protocol.approach_speed=0"], ["protocol.approach_speed", "=0", "> 0"]),
    (["protocol.lift_speed=-1"], ["protocol.lift_speed", "-1", "> 0"]),
    (["protocol.max_distance=0"], ["protocol.max_distance", "=0", "> 0"]),
    (["+protocol.hold_seconds=2"], ["protocol.hold_seconds", "2", "hold_duration"]),
    (["sampler.type=cone"], ["sampler.type", "'cone'", "hemisphere"]),
    (["sampler.polar_min_deg=-10"], ["sampler.polar_min_deg", "-10", ">= 0"]),
    (["sampler.polar_max_deg=120"], ["sampler.polar_max_deg", "120", "<= 90"]),
    (["sampler.polar_min_deg=80"], ["sampler.polar_min_deg", "80", "<= sampler.polar_max_deg (75"]),
    (["sampler.distance=0"], ["sampler.distance", "=0", "> 0"]),
    (["sampler.orientation_noise=-0.1"], ["sampler.orientation_noise", "-0.1", ">= 0"]),
    (["gripper.type=four_finger"], ["gripper.type", "'four_finger'", "urdf_gripper"]),
    (["gripper.urdf=no_such_hand.urdf"], ["gripper.urdf", "no_such_hand.urdf", "URDF file"]),
    (["gripper.urdf={broken_urdf}"], ["gripper.urdf", "broken.urdf", "parses as XML"]),
    (["gripper.urdf={not_a_robot}"], ["gripper.urdf", "not_a_robot.urdf", "<robot>", "<sdf>"]),
    (["object.urdf={meshless_urdf}"], ["object.urdf", "meshless.urdf", "mesh", "lost_mesh.obj"]),
    (["gripper.urdf=grippers/three_finger.urdf"], ["gripper.finger_joints", "left_gripper_joint", "three_finger.urdf",
                                                   "finger_0_proximal_joint"]),
    (["+gripper.finger_joints.thumb_joint=[0,1]"], ["gripper.finger_joints", "thumb_joint", "right_gripper_joint"]),
    (["gripper.tcp_xyz=[0,0]"], ["gripper.tcp_xyz", "[0, 0]", "a list of 3 numbers"]),
    (["gripper.finger_joints.left_gripper_joint=0.5"], ["gripper.finger_joints", "0.5", "a list of 2 numbers"]),
    (["gripper.finger_force=0"], ["gripper.finger_force", "=0", "> 0"]),
    (["features=symmetric", "features.symmetry=0"], ["features.symmetry", "=0", ">= 1"]),
    (["object.symmetry=0"], ["object.symmetry", "=0", ">= 1"]),
    (["object.scale=0"], ["object.scale", "=0", "> 0"]),
    (["object.mass=-1"], ["object.mass", "-1", "> 0"]),
    (["object.scale=big"], ["object.scale", "'big'", "a number"]),
    (["object=mesh"], ["object.mesh", "???", "mesh file"]),
    (["object=mesh", "object.mesh=/no/such/mesh.obj"], ["object.mesh", "/no/such/mesh.obj", "mesh file", "not found"]),
    # Object sets: empty, out of range, unknown, before anything is simulated.
    (["object=random_set", "object.limit=0"], ["object.limit", "=0", ">= 1"]),
    (["object=random_set", "object.split=test", "object.indices=[1,2,3]"], ["object.indices", "[1, 2, 3]",
                                                                           "at least one object"]),
    (["object=random_set", "object.indices=[5,1000]"], ["object.indices", "1000", "out of range"]),
    (["object=random_set", "object.split=validation"], ["object.split", "'validation'", "'train'"]),
    (["object=mesh_folder", "object.folder={empty_folder}"], ["object.folder", "no OBJ, STL or PLY"]),
    (["object=mesh_folder", "object.folder=/no/such/folder"], ["object.folder", "not found"]),
    # Novel objects: evaluation objects among the training ones, a curve of no objects, geometry in active rounds.
    (["object=random_set", "object.indices=[4,5]", "evaluate.objects={indices: [5, 7]}"],
     ["evaluate.objects", "random_5", "not trained on", "evaluate.other_scene=true"]),
    (["evaluate.objects={split: test}"], ["evaluate.objects", "split", "null for a single object"]),
    (["evaluate.learning_curve=[0,10]"], ["evaluate.learning_curve", "[0, 10]", "at least 1"]),
    (["features=geometry", "collect.sampling=active"], ["collect.sampling", "'active'", "features=geometry"]),
    (["features=geometry", "features.resolution=1"], ["features.resolution", "=1", ">= 2"]),
    # A mesh in another unit than metres (a 6 cm box in mm, one in 0.1 mm): the size before anything is simulated.
    (["object=mesh", "object.mesh={box_mesh}", "object.scale=1000"], ["object.scale", "1000", "60 m",
                                                                      "object.any_size=true"]),
    (["object=mesh", "object.mesh={box_mesh}", "object.scale=0.01"], ["object.scale", "0.01", "0.0006 m",
                                                                      "5 mm to 1 m"]),
    (["object=mesh", "object.mesh={box_urdf}"], ["object.mesh", "box.urdf", ".obj, .stl, .ply"]),
    (["object=mesh", "object.mesh={garbage_mesh}"], ["object.mesh", "garbage.stl", "with triangles"]),
    (["object=mesh", "object.mesh={open_mesh}"], ["object.mesh", "open.obj", "watertight"]),
    (["object=mesh", "object.mesh={flat_mesh}"], ["object.mesh", "flat.obj", "encloses a volume"]),
    (["object=mesh", "object.mesh={box_mesh}", "object.decomposition=vhacdd"], ["object.decomposition", "vhacdd",
                                                                               "coacd, vhacd, hull"]),
    (["object=mesh", "object.mesh={box_mesh}", "object.decomposition_options={depht: 3}"],
     ["object.decomposition_options", "depht", "coacd takes"]),
    (["object=mesh", "object.mesh={box_mesh}", "object.mass=0"], ["object.mass", "=0", "> 0"]),
    (["object=random", "object.index=1000"], ["object.index", "1000", "<= 999"]),
    (["object=mug", "object.rest_rpy=[0,0]"], ["object.rest_rpy", "[0, 0]", "3 numbers or null"]),
    (["gripper=parallel_jaw", "gripper.max_opening=0"], ["gripper.max_opening", "=0", "> 0"]),
    (["gripper=parallel_jaw", "gripper.finger_length=-0.05"], ["gripper.finger_length", "-0.05", "> 0"]),
    (["gripper=parallel_jaw", "gripper.finger_thickness=0"], ["gripper.finger_thickness", "=0", "> 0"]),
    (["gripper=parallel_jaw", "gripper.palm_size=[0.03,0.05,0.03]"], ["gripper.palm_size", "[0.03, 0.05, 0.03]",
                                                                     "overhang"]),
    (["gripper=parallel_jaw", "gripper.tcp_from_tip=0.2"], ["gripper.tcp_from_tip", "0.2",
                                                            "<= gripper.finger_length"]),
    (["gripper.contact_stiffness=5000"], ["gripper.contact_damping", "None", "contact_stiffness", "both null"]),
    (["gripper=parallel_jaw", "gripper.contact_damping=30"], ["gripper.contact_stiffness", "None", "both null"]),
    (["gripper.contact_stiffness=-5", "gripper.contact_damping=40"], ["gripper.contact_stiffness", "-5", "> 0"]),
    (["gripper=three", "gripper.couple_fingers=true"], ["gripper.couple_fingers", "True", "two driven finger joints",
                                                          "drives 6"]),
    (["gripper=wsg50", "gripper.sdf=no_such_hand.sdf"], ["gripper.sdf", "no_such_hand.sdf", "SDF file"]),
    (["gripper=wsg50", "gripper.sdf={jointless_sdf}"], ["gripper.sdf", "jointless.sdf", "joints to drive"]),
    (["gripper=wsg50", "gripper.sdf={broken_urdf}"], ["gripper.sdf", "broken.urdf", "parses as XML"]),
    (["gripper=panda", "gripper.closing_axis=[0,2,0]"], ["gripper.closing_axis", "[0, 2, 0]", "unit vector"]),
    (["gripper=panda", "gripper.max_opening=-0.08"], ["gripper.max_opening", "-0.08", "> 0"]),
    (["sampler=antipodal", "sampler.friction_coefficient=3"], ["sampler.friction_coefficient", "=3", "<= 2"]),
    (["sampler=antipodal", "sampler.friction_coefficient=0"], ["sampler.friction_coefficient", "=0", "> 0"]),
    (["sampler=antipodal", "sampler.approach_min_deg=70"], ["sampler.approach_min_deg", "70",
                                                            "sampler.approach_max_deg"]),
    (["sampler=antipodal", "gripper.max_opening=0"], ["gripper.max_opening", "=0", "> 0"]),
    (["sampler=antipodal", "gripper=panda", "gripper.closing_axis=[0,0,1]"], ["gripper.closing_axis", "[0.0, 0.0, 1.0]",
                                                                             "across the approach"]),
    (["sampler=antipodal", "object.urdf={visualless_urdf}"], ["sampler.type", "antipodal", "no surface mesh",
                                                              "no visual geometry"]),
    (["sampler=surface_normal", "object.urdf={visualless_urdf}"], ["sampler.type", "surface_normal",
                                                                   "no visual geometry"]),
    (["sampler=surface_normal", "sampler.depth_min=0.05"], ["sampler.depth_min", "0.05", "sampler.depth_max"]),
    (["collect.coverage_reference={missing_file}"], ["collect.coverage_reference", "missing.parquet", "existing"]),
    (["classifier.type=svm"], ["classifier.type", "'svm'", "random_forest"]),
    (["classifier.type=svn"], ["classifier.type", "'svn'", "hist_gradient_boosting", "svm"]),
    (["+classifier.params.n_trees=5"], ["classifier.params", "n_trees", "RandomForestClassifier"]),
    (["classifier.params.n_estimators=0"], ["classifier.params.n_estimators", "=0", "range [1, inf)"]),
    (["classifier.grid=[{max_depth:[-3]}]"], ["classifier.grid.max_depth", "-3", "range [1, inf)"]),
    (["classifier.grid=[{depth:[3]}]"], ["classifier.grid.depth", "[3]", "RandomForestClassifier"]),
    (["classifier.grid=[]"], ["classifier.grid", "[]", "at least one candidate"]),
    (["train.dataset=5"], ["train.dataset", "=5", "a dataset file path"]),
    (["stage=train"], ["train.dataset", "None", "stage=train"]),
    (["stage=train", "train.dataset={missing_file}"], ["train.dataset", "missing.parquet", "existing"]),
    (["train.dataset={wrong_columns}"], ["train.dataset", "wrong_columns.parquet", "missing", "rel_x", "success"]),
    (["stage=train", "train.dataset={damaged_dataset}"], ["train.dataset", "damaged.parquet", "readable"]),
    (["stage=train", "train.dataset={one_class}"], ["train.dataset", "one_class.parquet", "60 positives",
                                                     "of each label"]),
    (["stage=audit"], ["audit.dataset", "None", "stage=audit"]),
    (["stage=evaluate"], ["evaluate.model", "None", "stage=evaluate"]),
    (["evaluate.model={missing_file}"], ["evaluate.model", "missing.parquet", "existing .skops"]),
    (["evaluate.model={damaged_model}"], ["evaluate.model", "damaged.skops", "readable skops"]),
    (["evaluate.model={bare_model}"], ["evaluate.model", "bare.skops", "pipeline that selects its columns"]),
    (["evaluate.model={other_features_model}"], ["evaluate.model", "other_features.skops", "approach_polar",
                                                  "other features"]),
    (["stage=evaluate", "evaluate.model={tampered_model}"], ["evaluate.model", "tampered.skops", "refused",
                                                             "os.system"]),
]


def tiny_dataset(rows: int = 60, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    df = pd.DataFrame(rng.normal(0.0, 0.02, size=(rows, len(POSE_COLUMNS))), columns=POSE_COLUMNS)
    df["success"] = np.arange(rows) % 2 == 0
    return df.assign(grasp_id=range(rows), gripper="two", object="cube",
                     outcome=np.where(df["success"], "success", "dropped"), approach_polar=rng.uniform(0, 60, rows))


def fit_model(features: list[str]) -> object:
    """A real graspexp pipeline, from the project's own classifier factory."""
    data = tiny_dataset()
    return random_forest(features, seed=0, params={"n_estimators": 3}).pipeline.fit(data, data["success"])


def tamper(model_file: Path, out: Path, module: str, name: str, argument: str) -> Path:
    """A copy of a real model file whose pipeline's `memory` is rebuilt by calling `module.name(argument)`."""
    with zipfile.ZipFile(model_file) as source:
        entries = {entry: source.read(entry) for entry in source.namelist()}
    schema = json.loads(entries["schema.json"])
    call = json.loads(zipfile.ZipFile(io.BytesIO(sio.dumps((argument,)))).read("schema.json"))
    call = {key: value for key, value in call.items() if key not in ("protocol", "_skops_version")}
    call["__id__"], call["content"][0]["__id__"] = 1, 2
    schema["content"]["content"]["memory"] = {"__class__": name, "__module__": module, "content": call, "__id__": 3,
                                              "__loader__": "ConstructorFromReduceNode"}
    entries["schema.json"] = json.dumps(schema).encode()
    with zipfile.ZipFile(out, "w") as target:
        for entry, data in entries.items():
            target.writestr(entry, data)
    return out


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Small real files for the cases that name one."""
    d = tmp_path_factory.mktemp("inputs")
    tiny_dataset().to_parquet(d / "dataset.parquet")
    tiny_dataset().assign(success=True, outcome="success").to_parquet(d / "one_class.parquet")
    tiny_dataset().drop(columns=["rel_x", "success"]).to_parquet(d / "wrong_columns.parquet")
    (d / "damaged.parquet").write_bytes(b"PAR1 this is not a parquet file")
    (d / "broken.urdf").write_text('<robot name="hand"><link name="palm"></robot>')
    (d / "not_a_robot.urdf").write_text('<sdf version="1.6"><model name="hand"/></sdf>')
    (d / "meshless.urdf").write_text('<robot name="cube"><link name="base"><visual><geometry>'
                                     '<mesh filename="lost_mesh.obj"/></geometry></visual></link></robot>')
    trimesh.creation.box(extents=(0.04, 0.05, 0.06)).export(d / "box.obj")
    (d / "box.urdf").write_text('<robot name="box"><link name="base"/></robot>')
    (d / "visualless.urdf").write_text('<robot name="block"><link name="base"><inertial><mass value="0.1"/>'
                                       '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>'
                                       '<collision><geometry><box size="0.05 0.05 0.05"/></geometry></collision>'
                                       '</link></robot>')
    (d / "garbage.stl").write_bytes(b"solid nothing\nthis is not an STL file at all\n" * 3)
    opened = trimesh.creation.box(extents=(0.04, 0.05, 0.06))
    trimesh.Trimesh(opened.vertices, opened.faces[:-2]).export(d / "open.obj")
    flat = trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0.05, 0.05, 0]], [[0, 1, 2], [0, 3, 1], [0, 2, 3],
                                                                                      [1, 3, 2]], process=False)
    flat.export(d / "flat.obj")  # closed, but all four corners in one plane: no volume
    (d / "jointless.sdf").write_text('<sdf version="1.6"><model name="hand"><link name="palm"/>'
                                     '<joint name="mount" type="fixed"><parent>world</parent><child>palm</child>'
                                     '</joint></model></sdf>')
    sio.dump(fit_model(POSE_COLUMNS), d / "model.skops")
    sio.dump(fit_model([*POSE_COLUMNS, "approach_polar"]), d / "other_features.skops")
    data = tiny_dataset()
    bare = RandomForestClassifier(n_estimators=2).fit(data[POSE_COLUMNS].to_numpy(), data["success"])
    sio.dump(bare, d / "bare.skops")
    (d / "damaged.skops").write_bytes(b"PK\x03\x04 not a zip archive")
    tamper(d / "model.skops", d / "tampered.skops", "os", "system", f"touch {d / 'executed'}")
    made = {"dataset": "dataset.parquet", "one_class": "one_class.parquet", "wrong_columns": "wrong_columns.parquet",
            "damaged_dataset": "damaged.parquet", "broken_urdf": "broken.urdf", "not_a_robot": "not_a_robot.urdf",
            "meshless_urdf": "meshless.urdf", "model": "model.skops", "other_features_model": "other_features.skops",
            "bare_model": "bare.skops", "damaged_model": "damaged.skops", "tampered_model": "tampered.skops",
            "box_mesh": "box.obj", "box_urdf": "box.urdf", "garbage_mesh": "garbage.stl", "open_mesh": "open.obj",
            "flat_mesh": "flat.obj", "jointless_sdf": "jointless.sdf", "visualless_urdf": "visualless.urdf"}
    assert all((d / name).is_file() for name in made.values())
    (d / "empty").mkdir()
    return {"missing_file": str(d / "missing.parquet"), "executed": str(d / "executed"), "empty_folder": str(d / "empty"),
            **{key: str(d / name) for key, name in made.items()}}


def fill(override: str, files: dict[str, str]) -> str:
    """`{name}` -> the fixture's file; other braces (Hydra's list and dict syntax) stay."""
    for name, path in files.items():
        override = override.replace(f"{{{name}}}", path)
    return override


def test_the_catalogue_is_large() -> None:
    assert len(CATALOGUE) >= 30


@pytest.mark.slow
@pytest.mark.parametrize("overrides, words", CATALOGUE, ids=[" ".join(o) for o, _ in CATALOGUE])
def test_bad_input_fails_before_anything_runs(overrides: list[str], words: list[str], files: dict, small_cfg,
                                              tmp_path: Path) -> None:
    cfg = small_cfg(*(fill(override, files) for override in overrides))
    (tmp_path / "mlflow.db").unlink()  # the test's copy of the empty store: a mistake must not make one
    with pytest.raises(ConfigError) as raised:
        run(cfg, tmp_path / "run")
    message = str(raised.value)
    missing = [word for word in words if word not in message]
    assert not missing, f"{missing} not in: {message}"
    first, *rest = message.splitlines()
    assert len(rest) <= 1 and all(line.startswith("  hint: ") for line in rest), message
    # Nothing ran: no MLflow store was opened, nothing was simulated, no payload executed.
    assert not (tmp_path / "mlflow.db").exists()
    assert not (tmp_path / "run" / "chunks").exists()
    assert not Path(files["executed"]).exists()


# What a user sees from the command line: (arguments, words, whether a hint line follows). Few, since
# each start-up spends seconds importing; the catalogue above covers the messages themselves.
CLI_CASES: list[tuple[list[str], list[str], bool]] = [
    (["collect.num_grasps=abc"], ["collect.num_grasps='abc'", "an integer"], False),
    (["evaluate.model={tampered_model}"], ["evaluate.model", "refused", "os.system"], True),
    # A typo in a declared key: the closest keys, not Hydra's advice to append it.
    (["collect.num_grasp=5"], ["collect.num_grasp=5", "did you mean collect.num_grasps"], False),
    (["protocol.hold_durtion=1.0"], ["protocol.hold_durtion", "did you mean protocol.hold_duration"], False),
    (["colect.num_grasps=5"], ["colect.num_grasps", "did you mean collect.num_grasps"], False),
    (["object=mesh", "object.mesh=~/meshes/part.stl"],  # the shell leaves a ~ after '=': Hydra's parser refuses it
     ["object.mesh=", "'~/meshes/part.stl'", "object.mesh=$HOME/meshes/part.stl", "\"object.mesh='~/meshes/part.stl'\""],
     False),
]
HYDRA_APPEND = ["classifier.params.max_depth=5"]  # a key of a free-form mapping: adding it with + is the answer


def stderr_lines(done: subprocess.CompletedProcess) -> list[str]:
    """Non-blank stderr lines, without the banner the pybullet module prints when it is imported."""
    return [line for line in done.stderr.splitlines() if line.strip() and not line.startswith("pybullet build time")]


@pytest.fixture(scope="module")
def cli(files: dict, tmp_path_factory: pytest.TempPathFactory) -> list[subprocess.CompletedProcess]:
    """The CLI_CASES and then the free-form key, all started at once."""
    d = tmp_path_factory.mktemp("cli")
    env = {key: value for key, value in os.environ.items() if key != "HYDRA_FULL_ERROR"}
    argv = [[fill(override, files) for override in args] for args, _, _ in CLI_CASES] + [HYDRA_APPEND]
    tracking = tracking_overrides(d)
    (d / "mlflow.db").unlink()  # a mistake must not make a store
    started = [subprocess.Popen([sys.executable, "run.py", *SMALL, *tracking, *args,
                                 f"hydra.run.dir={d / f'run{i}'}"], cwd=ROOT, env=env, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
               for i, args in enumerate(argv)]
    done = []
    for process in started:
        out, err = process.communicate(timeout=300)
        done.append(subprocess.CompletedProcess(process.args, process.returncode, out, err))
    assert not (d / "mlflow.db").exists()
    return done


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(CLI_CASES)), ids=[" ".join(args) for args, _, _ in CLI_CASES])
def test_cli_prints_one_line_and_exits_non_zero(cli: list, files: dict, index: int) -> None:
    _, words, hint = CLI_CASES[index]
    done = cli[index]
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    lines = stderr_lines(done)
    assert len(lines) == 1 + hint and lines[0].startswith("error: "), done.stderr
    assert not hint or lines[1].startswith("  hint: ")
    assert all(word in lines[0] for word in words), lines[0]
    assert lines[0].removeprefix("error: ") not in done.stdout  # said once, not again as a log line
    assert not Path(done.args[-1].removeprefix("hydra.run.dir=")).exists()  # no run folder left for a config error
    assert not Path(files["executed"]).exists()


@pytest.mark.slow
def test_cli_key_of_a_free_form_mapping_gets_hydras_advice_to_add_it(cli: list) -> None:
    done = cli[len(CLI_CASES)]
    assert done.returncode != 0 and "Traceback" not in done.stderr
    lines = stderr_lines(done)
    assert len(lines) <= 6 and "Could not override 'classifier.params.max_depth'" in lines[0], done.stderr
    assert any("+classifier.params.max_depth=5" in line for line in lines)


def test_a_mesh_of_any_size_is_taken_when_asked(files: dict, tmp_path: Path) -> None:
    from graspexp.sim.registries import OBJECTS

    giant = OBJECTS.build({"type": "mesh_object", "mesh": fill("{box_mesh}", files), "scale": 1000.0,
                           "any_size": True, "decomposition": "hull"}, cache_dir=str(tmp_path))
    assert giant.scale == 1000.0


def test_a_path_that_starts_with_a_tilde_is_under_the_home_folder(files: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HOME", str(Path(files["box_mesh"]).parent))
    settings = Settings.from_config(compose_config(["object=mesh", "object.mesh='~/box.obj'",
                                                    "evaluate.model='~/model.skops'"]))
    assert settings.object["mesh"] == files["box_mesh"]
    assert settings.evaluate.model == files["model"]


def test_unwritable_run_directory_fails_before_anything_runs(small_cfg, tmp_path: Path) -> None:
    # chmod does not stop root, who runs these tests; no one can make a directory inside a regular file.
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    cfg = small_cfg()
    (tmp_path / "mlflow.db").unlink()
    with pytest.raises(ConfigError) as raised:
        run(cfg, blocker / "run")
    message = str(raised.value)
    assert "run directory" in message and str(blocker / "run") in message and "Not a directory" in message
    assert not (tmp_path / "mlflow.db").exists()


@contextmanager
def file_size_limit(nbytes: int) -> Iterator[None]:
    """Writes past `nbytes` fail in the kernel (EFBIG), as writes on a full disk fail (ENOSPC): a real
    refusal that root is subject to too, without a tiny filesystem to fill. SIGXFSZ would kill the
    process instead, so it is ignored meanwhile."""
    limits = resource.getrlimit(resource.RLIMIT_FSIZE)
    handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, limits[1]))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limits)
        signal.signal(signal.SIGXFSZ, handler)


def test_full_disk_while_saving_the_model_keeps_earlier_files(small_cfg, files: dict, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    earlier = shutil.copy(files["model"], run_dir / "model.skops")  # e.g. from the run being resumed here
    before = Path(earlier).read_bytes()
    cfg = small_cfg("stage=train", f"train.dataset={files['dataset']}", "tracking.enabled=false")
    with file_size_limit(100_000), pytest.raises(DiskFault) as raised:
        run(cfg, run_dir)  # the confusion matrix (~10 kB) fits, the new model (~300 kB) does not
    message = str(raised.value)  # a fault of the machine, not of the config: its own kind and exit status
    assert str(run_dir) in message and "File too large" in message and "intact" in message
    assert "model.skops" in message and len(message.splitlines()) == 1 and raised.value.exit_status == 74
    assert Path(earlier).read_bytes() == before  # the failed overwrite left the earlier model whole
    assert (run_dir / "confusion_matrix_train.png").stat().st_size > 0
    assert not [path.name for path in run_dir.iterdir() if "partial" in path.name]


@pytest.mark.parametrize("module, name, argument", [
    ("os", "system", "touch {marker}"),
    ("builtins", "exec", "open({marker!r}, 'w').close()"),
])
def test_tampered_model_is_refused_and_never_executed(module: str, name: str, argument: str, files: dict,
                                                      small_cfg, tmp_path: Path) -> None:
    marker = tmp_path / "executed"
    tampered = tamper(Path(files["model"]), tmp_path / "tampered.skops", module, name,
                      argument.format(marker=str(marker)))
    # The payload is live: a loader that trusts whatever the file asks for runs it.
    sio.load(tampered, trusted=sio.get_untrusted_types(file=tampered))
    assert marker.exists()
    marker.unlink()
    with pytest.raises(ConfigError) as raised:
        run(small_cfg("stage=evaluate", f"evaluate.model={tampered}"), tmp_path / "run")
    assert "refused" in str(raised.value) and f"{module}.{name}" in str(raised.value)
    assert not marker.exists()


@pytest.mark.slow
def test_tampered_mlflow_model_is_refused_though_its_mlmodel_trusts_it(files: dict, tmp_path: Path) -> None:
    """mlflow.sklearn.load_model trusts the types the model's own MLmodel lists; load_model does not."""
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    experiment = mlflow.create_experiment("tamper", artifact_location=(tmp_path / "artifacts").as_uri())
    model = sio.load(files["model"], trusted=list(TRUSTED_TYPES))
    with mlflow.start_run(experiment_id=experiment):
        uri = mlflow.sklearn.log_model(model, name="model", serialization_format="skops", pip_requirements=[],
                                       skops_trusted_types=list(TRUSTED_TYPES)).model_uri
    assert len(load_model(uri).predict(tiny_dataset())) == 60  # untampered, it loads through the same path
    (stored,) = (tmp_path / "artifacts").rglob("model.skops")
    marker = tmp_path / "executed"
    tamper(stored, stored, "os", "system", f"touch {marker}")
    mlmodel = stored.parent / "MLmodel"
    spec = yaml.safe_load(mlmodel.read_text())
    spec["flavors"]["sklearn"]["skops_trusted_types"].append("os.system")
    mlmodel.write_text(yaml.safe_dump(spec))
    mlflow.sklearn.load_model(uri)
    assert marker.exists()  # mlflow's own loader runs the payload
    marker.unlink()
    with pytest.raises(ConfigError, match="refused .*os.system"):
        load_model(uri)
    assert not marker.exists()

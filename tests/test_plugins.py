"""A researcher's own components outside the package: a gripper type, an object type and a stage from a folder of
their own (docs/how-to/own), found through `plugins` and Hydra's search path, run as graspexp's own do, in worker
processes too; the project's conf/ and generated pages do not change."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from conftest import ROOT
from graspexp.core.errors import ConfigError
from graspexp.core.registry import import_plugins

OWN = ROOT / "docs" / "how-to" / "own"
SMALL = ["debug=small", "sampler=hemisphere_wide", "collect.num_grasps=12", "tracking.enabled=false", "collect.progress=false"]


def run_py(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "run.py", *args], cwd=ROOT, capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_a_gripper_an_object_type_and_a_stage_of_ones_own_run_from_outside_the_package(tmp_path: Path) -> None:
    plugins = f"plugins=[{OWN / 'my_components.py'}]"
    collected = run_py(plugins, f"hydra.searchpath=[file://{OWN / 'conf'}]", "gripper=wide_jaw", "object=cylinder",
                       "stage=collect", "executor.workers=2", *SMALL, f"hydra.run.dir={tmp_path / 'collect'}",
                       f"paths.outputs={tmp_path / 'outputs'}")
    assert collected.returncode == 0, collected.stderr
    assert "pybullet build time" not in collected.stdout + collected.stderr
    rows = pd.read_parquet(tmp_path / "collect" / "dataset.parquet")
    assert len(rows) == 12 and set(rows["gripper"]) == {"wide_jaw"} and set(rows["object"]) == {"cylinder"}
    assert rows["success"].any()  # the hand's wider opening and the cylinder's body, in the pool's workers
    summarised = run_py(plugins, "stage=summary", f"summary.dataset={tmp_path / 'collect' / 'dataset.parquet'}",
                        *SMALL, f"hydra.run.dir={tmp_path / 'summary'}", f"paths.outputs={tmp_path / 'outputs'}")
    assert summarised.returncode == 0, summarised.stderr
    table = pd.read_csv(tmp_path / "summary" / "summary.csv")
    assert table["count"].sum() == (rows["outcome"] != "unstable").sum()
    # Nothing of them is the project's: its conf/ holds no option of theirs, its generated pages name none.
    assert not (ROOT / "conf" / "gripper" / "wide_jaw.yaml").exists()
    assert "wide_jaw" not in (ROOT / "README.md").read_text()


def test_a_plugin_that_does_not_import_is_one_line_naming_it(tmp_path: Path) -> None:
    broken = tmp_path / "broken.py"
    broken.write_text("import not_a_module_anywhere\n")
    with pytest.raises(ConfigError, match=r"plugins='.*broken\.py' is not valid: expected a module of one's own that "
                                          r"imports\n  hint: ModuleNotFoundError") as caught:
        import_plugins([str(broken)])
    assert "\n" not in str(caught.value).split("\n  hint")[0]
    with pytest.raises(ConfigError, match=r"plugins='.*missing\.py' is not valid: expected a module name, or an existing"):
        import_plugins([str(tmp_path / "missing.py")])
    with pytest.raises(ConfigError, match=r"plugins='no_such_package_here'"):
        import_plugins(["no_such_package_here"])


def test_a_plugin_is_imported_once_and_its_types_are_found() -> None:
    # In a process of its own: the suite's own registries stay graspexp's (the generated pages are checked there).
    script = f"""
from graspexp.core.registry import import_plugins
from graspexp.sim.registries import OBJECTS
import_plugins([{str(OWN / "my_components.py")!r}])
import_plugins([{str(OWN / "my_components.py")!r}])  # again: nothing registered twice
cylinder = OBJECTS.build({{"type": "cylinder", "radius": 0.02}})
assert cylinder.name == "cylinder" and cylinder.radius == 0.02 and cylinder.surface_mesh().is_watertight
print("ok")
"""
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr

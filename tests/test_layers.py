"""The layers as the code draws them: who imports whom, and what a notebook that loads a model needs.

`core` at the bottom, `dataset` the contract, `sim` and `learn` side by side above it, `execution` (how trials
run) above `sim`, `tracking` beside them, `stages` composing all of them, `config` (conf/ over the settings' schemas) above the stages and `cli` on
top, beside `launcher` (how a sweep's jobs start). Only `sim` loads PyBullet.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

PACKAGE = ROOT / "src" / "graspexp"
DATA = ROOT / "tests" / "data"
# layer -> the layers it may import (itself always)
ALLOWED = {
    "core": set(),
    "dataset": {"core"},
    "sim": {"core", "dataset"},
    "execution": {"core", "dataset", "sim"},  # how trials run: its workers build simulators
    "learn": {"core", "dataset"},
    "tracking": {"core"},
    "stages": {"core", "dataset", "sim", "execution", "learn", "tracking"},
    "config": {"core", "stages"},  # conf/ composed over the schemas the settings declare
    "reference": {"core", "config", "stages"},  # the config reference generated from both
    "launcher": {"core", "tracking"},  # how a sweep's jobs start (it names the modules a job imports, as text)
    "cli": {"core", "config", "stages", "tracking", "launcher"},
    "graspexp": set(),  # the package's own __init__: names load lazily, on first use
}
ENGINE = ("pybullet", "pybullet_data", "pybullet_utils")


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "graspexp"


def imports(path: Path) -> set[str]:
    """Every module `path` imports, at its top or inside functions, leaving out `if TYPE_CHECKING:` blocks."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING":
            node.body = []
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found |= {f"{node.module}.{alias.name}" for alias in node.names}  # a submodule imported by name
    return found


MODULES = {module_name(path): path for path in sorted(PACKAGE.rglob("*.py"))}
GRAPH = {name: {found for found in imports(path) if found in MODULES and found != name}
         for name, path in MODULES.items()}


@pytest.mark.parametrize("module", sorted(MODULES))
def test_a_module_imports_only_the_layers_beneath_it(module: str) -> None:
    climbing = sorted(target for target in GRAPH[module]
                      if layer(target) != layer(module) and layer(target) not in ALLOWED[layer(module)])
    assert not climbing, f"{module} imports {climbing}"


def test_the_import_graph_has_no_cycle() -> None:
    state: dict[str, str] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = "open"
        for target in sorted(GRAPH[node]):
            assert state.get(target) != "open", f"import cycle: {' -> '.join([*path, node, target])}"
            if target not in state:
                visit(target, [*path, node])
        state[node] = "done"

    for module in sorted(GRAPH):
        if module not in state:
            visit(module, [])


def test_only_the_simulation_imports_pybullet() -> None:
    users = sorted(name for name, path in MODULES.items()
                   if any(found.split(".")[0] in ENGINE for found in imports(path)))
    assert users and all(layer(name) == "sim" for name in users), users


@pytest.mark.slow
def test_a_saved_model_loads_and_predicts_without_pybullet() -> None:
    # The model was saved by the code before the layers moved (tests/data/model_before_layout.skops): it names
    # graspexp.features.GraspFeatures, which now lives in graspexp.learn.features. Its predictions are stored.
    script = f"""
import json, sys
for name in {ENGINE!r}:
    sys.modules[name] = None  # any import of the engine now fails
from graspexp import load_dataset, load_model, success_probability
model = load_model({str(DATA / 'model_before_layout.skops')!r})
rows = load_dataset({str(DATA / 'model_before_layout_rows.csv')!r})
print(json.dumps({{"probabilities": success_probability(model, rows).tolist(),
                  "predicted": [bool(v) for v in model.predict(rows)], "threshold": float(model.threshold)}}))
"""
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.splitlines()[-1]) == json.loads((DATA / "model_before_layout_predictions.json")
                                                                  .read_text())

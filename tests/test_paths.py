"""Every path's default is conf/paths' alone: `paths.outputs=X` moves every run folder, the MLflow store and every
file a hand or an object generates, for every gripper and object option, wherever run.py is started."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import compose_config, options
from graspexp.stages.scene import Scene
from graspexp.stages.settings import Settings

HULL = "object.decomposition=hull"  # where the files go is tested, not how finely a mesh is split: the quickest
EXTRA = {"mesh": ["object.mesh=bunny.obj", "object.scale=0.04", HULL], "bunny": [HULL], "random_set": ["object.limit=1"],
         "presets": ["object.limit=1"], "mesh_folder": ["object.folder={folder}", HULL]}
CHOICES = [f"gripper={option}" for option in options("gripper")] + [f"object={option}" for option in options("object")]


@pytest.mark.parametrize("choice", CHOICES)
def test_paths_outputs_moves_every_folder_and_generated_file(choice: str, tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    start, outputs, folder = tmp_path / "start", tmp_path / "elsewhere", tmp_path / "meshes"
    for made in (start, folder):
        made.mkdir()
    (folder / "block.obj").write_text(_box())
    monkeypatch.chdir(start)
    extra = [item.format(folder=folder) for item in EXTRA.get(choice.split("=")[1], [])]
    settings = Settings.from_config(compose_config([choice, *extra, f"paths.outputs={outputs}"]))
    paths = settings.paths
    assert all(Path(path).is_relative_to(outputs) for path in (paths.runs, paths.multirun, paths.assets))
    assert str(outputs) in settings.tracking.uri and str(outputs) in settings.tracking.artifact_root
    scene = Scene(settings)
    scene.gripper  # noqa: B018 - its generated files, if any
    for member in scene.members:  # each object built and prepared: its decomposition, its URDF
        member.object  # noqa: B018
    assert not any(start.iterdir()), f"{choice} wrote {sorted(path.name for path in start.iterdir())} outside " \
                                     "paths.outputs"
    generated = [path for path in outputs.rglob("*") if path.is_file()]
    assert all(path.is_relative_to(Path(paths.assets)) for path in generated)


def _box() -> str:
    """A closed 4 x 5 x 6 cm box as OBJ text."""
    import trimesh

    return trimesh.exchange.obj.export_obj(trimesh.creation.box((0.04, 0.05, 0.06)))


def test_no_path_default_is_said_in_the_code() -> None:
    # The roots have no default of their own, the tracking store none, and no hand or object type takes a folder
    # key: where generated files go is paths.assets, handed to each as it is built.
    import inspect

    from graspexp.core.settings import declared_fields
    from graspexp.stages.settings import COMPONENTS, PathSettings
    from graspexp.tracking.tracker import TrackingSettings

    assert all(field.default is inspect.Parameter.empty for field in declared_fields(PathSettings).values())
    assert declared_fields(TrackingSettings)["uri"].default is inspect.Parameter.empty
    for group in ("gripper", "object"):
        registry = COMPONENTS[group]
        for name in registry.names():
            keys = set(declared_fields(registry.get(name))) - set(registry.runtime)
            assert "cache_dir" not in keys, f"{group} type {name} declares a cache_dir key"

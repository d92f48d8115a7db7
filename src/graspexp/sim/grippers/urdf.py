"""The URDF hand (`urdf_gripper`): a hand on a free base from a URDF, its TCP, driven joints, motors and geometry
given in its YAML."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from graspexp.core.settings import Spec
from graspexp.sim.assets import check_urdf, materialize, resolve_asset
from graspexp.sim.grippers.jointed import JointedHand, ModelHandParameters, driven_joints
from graspexp.sim.registries import GRIPPERS


@dataclass(frozen=True, kw_only=True)
class UrdfParameters(ModelHandParameters):
    urdf: Annotated[str, Spec("the hand's URDF: a path, or relative to assets/ or pybullet_data")]


@GRIPPERS.register("urdf_gripper")
class UrdfGripper(JointedHand):
    """A hand on a free base from a URDF: the TCP in its base link frame, each driven joint's [open, closed]
    positions, the motors' limits and the hand's geometry for samplers. A URDF that names
    `package://pybullet_data/` meshes is loaded through a copy in the asset cache (`cache_dir`, paths.assets)."""

    Parameters = UrdfParameters

    def __init__(self, name: str, cache_dir: str, **parameters: Any) -> None:
        p = UrdfParameters(**parameters)
        path = resolve_asset(p.urdf, "gripper.urdf")
        check_urdf("gripper.urdf", p.urdf, path, driven_joints(p.finger_joints))
        super().__init__(**p.hand(materialize(path, Path(cache_dir).resolve()), name))

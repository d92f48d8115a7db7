"""A hand from an SDF file: PyBullet's loadSDF instead of loadURDF, everything else as for a URDF hand."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from pybullet_utils.bullet_client import BulletClient

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.sim.assets import check_joints, find_mesh, parse_model, resolve_asset
from graspexp.sim.grippers.jointed import JointedHand, ModelHandParameters, driven_joints
from graspexp.sim.pose import Pose
from graspexp.sim.registries import GRIPPERS


@dataclass(frozen=True, kw_only=True)
class SdfParameters(ModelHandParameters):
    sdf: Annotated[str, Spec("the hand's SDF: a path, or relative to assets/ or pybullet_data")]


@GRIPPERS.register("sdf_gripper")
class SdfGripper(JointedHand):
    """A hand on a free base from an SDF file holding one model (one multibody, as PyBullet loads it), its TCP
    given in that model's base link frame. The parameters are the URDF hand's, with `sdf` for `urdf`; the
    pose the SDF gives its model is replaced by the one the trial asks for."""

    Parameters = SdfParameters

    def __init__(self, name: str, **parameters: Any) -> None:
        p = SdfParameters(**parameters)
        path = resolve_asset(p.sdf, "gripper.sdf", "SDF")
        check_sdf(p.sdf, path, driven_joints(p.finger_joints))
        super().__init__(**p.hand(path, name))

    def _load_body(self, client: BulletClient, link: Pose) -> int:
        (body,) = client.loadSDF(str(self.model))
        client.resetBasePositionAndOrientation(body, link.position, link.orientation)
        return body


def check_sdf(value: str, path: Path, joints: dict[str, tuple[float, float]]) -> None:
    """The file parses as an SDF with one model, whose meshes exist and which has joints that move, among
    them every one of `joints`."""
    key = "gripper.sdf"
    models = list(parse_model(key, value, path, "sdf").iter("model"))
    if len(models) != 1:
        raise ConfigError(key, value, "an SDF file with one <model>", f"{path} has {len(models)}")
    for uri in models[0].iter("uri"):
        if find_mesh(uri.text or "", path) is None:
            raise ConfigError(key, value, "an SDF whose mesh files exist", f"{path} names the missing mesh {uri.text}")
    moving = {joint.get("name") for joint in models[0].iter("joint") if joint.get("type") != "fixed"}
    if not moving:
        raise ConfigError(key, value, "an SDF whose model has joints to drive", f"{path} has no joint that moves")
    check_joints(path, moving, joints)

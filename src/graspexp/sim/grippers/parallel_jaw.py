"""A parallel-jaw hand generated from its dimensions alone: a researcher's own two-finger hand without a URDF.

The URDF is built from boxes. Its base link is the palm, framed at the centre of the palm's back face (where a
wrist flange would be), z towards the fingertips (the approach), the fingers closing along y. Each finger is a
prismatic joint on the palm's front face whose value is the distance from the centre plane to its pad, so
closed is 0 and fully open is `max_opening` / 2. The TCP sits between the pads, `tcp_from_tip` short of the tips.

A position-controlled finger in PyBullet presses with at most about 0.95 x solver iterations x finger mass x
speed / time step, whatever force limit is set above that, and two saturated fingers push unequally and shove
the object. The default finger mass therefore puts that ceiling at twice `finger_force` for the run's physics (its
solver iterations and time step), so the force limit is the force the pads press with.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Spec
from graspexp.sim.assets import cached_file
from graspexp.sim.grippers.hand import HandGeometry
from graspexp.sim.grippers.jointed import HandParameters, JointedHand, Surfaces
from graspexp.sim.physics import PhysicsSettings
from graspexp.sim.registries import GRIPPERS

SATURATION = 0.95  # measured ratio of a position motor's force ceiling to iterations x mass x speed / time step
MIN_FINGER_MASS = 0.02  # kg


def required_finger_mass(finger_force: float, finger_speed: float, physics: PhysicsSettings) -> float:
    """The finger mass (kg) whose position motor at `finger_speed` (m/s) can just press with `finger_force` (N)
    under the solver iterations and time step of `physics`."""
    return finger_force * physics.time_step / (SATURATION * physics.solver_iterations * finger_speed)


@dataclass(frozen=True, kw_only=True)
class ParallelJawParameters(HandParameters):
    max_opening: Annotated[float, Spec("distance between the pads fully open", "m", gt=0)] = 0.085
    finger_length: Annotated[float, Spec("finger length along the approach", "m", gt=0)] = 0.05
    finger_width: Annotated[float, Spec("finger width across the closing direction", "m", gt=0)] = 0.02
    finger_thickness: Annotated[float, Spec("finger thickness along the closing direction", "m", gt=0)] = 0.01
    palm_size: Annotated[tuple[float, float, float] | None, Spec(
        "palm box (x, y, z); null: finger width + 1 cm, the open fingers' span + 1 cm, 3 cm", "m",
        allowed="a list of 3 positive numbers or null")] = None
    palm_mass: Annotated[float, Spec("palm mass", "kg", gt=0)] = 0.5
    finger_mass: Annotated[float | None, Spec("mass of each finger; null: enough for the motor to press "
                                              "with twice finger_force", "kg", gt=0)] = None
    pad_friction: Annotated[float, Spec("friction coefficient of the pads (and the palm)", ge=0)] = 1.0
    finger_force: Annotated[float, Spec("motor force limit per finger", "N", gt=0)] = 20.0
    finger_speed: Annotated[float, Spec("motor velocity limit", "m/s", gt=0)] = 0.1
    tcp_from_tip: Annotated[float | None, Spec("TCP distance from the fingertips; null: half the finger length",
                                               "m", ge=0, le="gripper.finger_length")] = None


@GRIPPERS.register("parallel_jaw")
class ParallelJaw(JointedHand):
    """Two flat box fingers on a box palm, from dimensions in m, masses in kg, force in N and speed in m/s. The
    generated URDF goes into the asset cache (`cache_dir`, paths.assets; named after its content) and the job keeps a copy as the run's
    `gripper.urdf`. Its geometry for samplers: `max_opening`, the finger length as `finger_depth`, closing
    along TCP y.

    `physics` is the run's, passed by the code (no config key sets it): the default finger mass is sized for it."""

    Parameters = ParallelJawParameters

    def __init__(self, name: str, cache_dir: str, physics: PhysicsSettings = PhysicsSettings(), **parameters: Any) -> None:
        p = self.Parameters(**parameters)
        span = p.max_opening + 2.0 * p.finger_thickness
        palm = (p.finger_width + 0.01, span + 0.01, 0.03) if p.palm_size is None else tuple(map(float, p.palm_size))
        if min(palm) <= 0 or palm[1] < span - 1e-9:
            raise ConfigError("gripper.palm_size", list(palm), f"3 positive numbers, y at least max_opening + 2 "
                              f"finger_thickness ({span:.6g} m): the open fingers must not overhang the palm")
        mass = max(MIN_FINGER_MASS, 2.0 * required_finger_mass(p.finger_force, p.finger_speed, physics)) \
            if p.finger_mass is None else float(p.finger_mass)
        from_tip = p.finger_length / 2.0 if p.tcp_from_tip is None else float(p.tcp_from_tip)
        text = jaw_urdf(name, p.max_opening, (p.finger_width, p.finger_thickness, p.finger_length), palm,
                        p.palm_mass, mass)
        self.generated = cached_file(Path(cache_dir).resolve(), name, ".urdf", text.encode())
        half = round(p.max_opening / 2.0, 9)
        joints = {"left_finger_joint": (half, 0.0), "right_finger_joint": (half, 0.0)}
        self.finger_mass = mass
        super().__init__(model=self.generated, name=name, tcp_xyz=(0.0, 0.0, palm[2] + p.finger_length - from_tip),
                         tcp_rpy=(0.0, 0.0, 0.0), finger_joints=joints, finger_force=p.finger_force,
                         finger_speed=p.finger_speed, base_force=p.base_force,
                         geometry=HandGeometry(float(p.max_opening), float(p.finger_length), (0.0, 1.0, 0.0)),
                         surfaces=Surfaces.checked(p.pad_friction, p.spinning_friction, p.contact_stiffness,
                                                   p.contact_damping), couple_fingers=p.couple_fingers)


def box_inertia(mass: float, size: tuple[float, float, float]) -> tuple[float, float, float]:
    x, y, z = size
    return mass * (y * y + z * z) / 12.0, mass * (x * x + z * z) / 12.0, mass * (x * x + y * y) / 12.0


def _link(name: str, mass: float, size: tuple[float, float, float], centre: tuple[float, float, float],
          material: str) -> str:
    origin = f'<origin xyz="{centre[0]:.9g} {centre[1]:.9g} {centre[2]:.9g}" rpy="0 0 0"/>'
    box = f'<box size="{size[0]:.9g} {size[1]:.9g} {size[2]:.9g}"/>'
    ixx, iyy, izz = box_inertia(mass, size)
    return f"""
  <link name="{name}">
    <inertial>
      {origin}
      <mass value="{mass:.9g}"/>
      <inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/>
    </inertial>
    <visual>{origin}<geometry>{box}</geometry><material name="{material}"/></visual>
    <collision>{origin}<geometry>{box}</geometry></collision>
  </link>"""


def jaw_urdf(name: str, max_opening: float, finger: tuple[float, float, float], palm: tuple[float, float, float],
             palm_mass: float, finger_mass: float) -> str:
    """The hand's URDF text: palm, and per side a finger link whose y = 0 plane is its pad face, on a prismatic
    joint from 0 (closed) to `max_opening` / 2. `finger` is (width, thickness, length)."""
    width, thickness, length = finger
    parts = [_link("palm", palm_mass, palm, (0.0, 0.0, palm[2] / 2.0), "palm")]
    for side, sign in (("left", 1), ("right", -1)):
        parts.append(_link(f"{side}_finger", finger_mass, finger, (0.0, sign * thickness / 2.0, length / 2.0), "pad"))
        parts.append(f"""
  <joint name="{side}_finger_joint" type="prismatic">
    <parent link="palm"/>
    <child link="{side}_finger"/>
    <origin xyz="0 0 {palm[2]:.9g}" rpy="0 0 0"/>
    <axis xyz="0 {sign} 0"/>
    <limit lower="0" upper="{max_opening / 2.0:.9g}" effort="1000" velocity="10"/>
  </joint>""")
    return f"""<?xml version="1.0"?>
<!-- {name}: a parallel-jaw hand generated by graspexp (graspexp.sim.grippers.parallel_jaw) from its dimensions:
     opening up to {max_opening:.9g} m, fingers {length:.9g} long, {width:.9g} wide, {thickness:.9g} thick
     ({finger_mass:.6g} kg), palm {palm[0]:.9g} x {palm[1]:.9g} x {palm[2]:.9g} m ({palm_mass:.6g} kg). -->
<robot name="{name}">
  <material name="palm"><color rgba="0.3 0.3 0.35 1"/></material>
  <material name="pad"><color rgba="0.15 0.15 0.15 1"/></material>{"".join(parts)}
</robot>
"""

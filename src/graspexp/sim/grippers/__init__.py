"""Gripper types: a URDF hand (`urdf_gripper`), an SDF hand (`sdf_gripper`) and a parallel jaw generated from
its dimensions (`parallel_jaw`), all one `Gripper` to the world and the trial."""

from graspexp.sim.grippers.base import Gripper, HandGeometry
from graspexp.sim.grippers.parallel_jaw import ParallelJaw
from graspexp.sim.grippers.sdf import SdfGripper

__all__ = ["Gripper", "HandGeometry", "ParallelJaw", "SdfGripper"]

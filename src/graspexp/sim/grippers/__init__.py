"""Gripper types: a URDF hand (`urdf_gripper`), an SDF hand (`sdf_gripper`) and a parallel jaw generated from
its dimensions (`parallel_jaw`), each a `Hand` to the world, the trial and the samplers."""

from graspexp.sim.grippers.base import FloatingHand, UrdfGripper
from graspexp.sim.grippers.hand import Hand, HandGeometry
from graspexp.sim.grippers.parallel_jaw import ParallelJaw
from graspexp.sim.grippers.sdf import SdfGripper

__all__ = ["FloatingHand", "Hand", "HandGeometry", "ParallelJaw", "SdfGripper", "UrdfGripper"]

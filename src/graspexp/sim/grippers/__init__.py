"""Gripper types: a URDF hand (`urdf_gripper`), an SDF hand (`sdf_gripper`) and a parallel jaw generated from its
dimensions (`parallel_jaw`), each a `Hand` to the world, the trial and the samplers. The registry imports each module
here; a new gripper type is a module of its own."""

"""Simulation: grippers, objects and samplers in a PyBullet world, the grasp trial, and collecting trials
at scale. The only layer that loads PyBullet; it writes the rows graspexp.dataset describes."""

import graspexp.sim.engine  # noqa: F401  (first: PyBullet loads without printing, whichever module asks for it)

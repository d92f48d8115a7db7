# pybullet_data's mug (objects/mug.urdf, six convex hulls) at 0.6 scale: a 5.3 cm body with a handle. Its rest is
# found by a seeded drop (it rights itself: its URDF puts the centre of mass at its bottom).
defaults:
  - /schema/object/urdf_object@_here_
  - _self_

urdf: objects/mug.urdf
scale: 0.6
rest_rpy: null       # found: dropped in a random orientation from rest_seed, settled until at rest
approach_depth: null # a fifth of its height at rest, short of the centre

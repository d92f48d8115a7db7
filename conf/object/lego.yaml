# pybullet_data's 2 x 2 lego brick (lego/lego.urdf; its collision shape is a 3.2 x 3.2 x 2.3 cm box); rest found
# by a seeded drop.
defaults:
  - /schema/object/urdf_object@_here_
  - _self_

urdf: lego/lego.urdf
rest_rpy: null       # found: dropped in a random orientation from rest_seed, settled until at rest
approach_depth: null # a fifth of its height at rest, short of the centre

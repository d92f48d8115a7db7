# pybullet_data's teddy bear (teddy_vhacd.urdf, 15 convex hulls) at 0.6 scale, about 5 x 6 x 4 cm; rest found by
# a seeded drop. (teddy_large.urdf keeps the small bear's centre of mass at a corner and rolls: not used.)
defaults:
  - /schema/object/urdf_object@_here_
  - _self_

urdf: teddy_vhacd.urdf
scale: 0.6
rest_rpy: null       # found: dropped in a random orientation from rest_seed, settled until at rest
approach_depth: null # a fifth of its height at rest, short of the centre

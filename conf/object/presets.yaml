# The pybullet_data presets as one set: cube, duck, mug, teddy and lego, each member as its own option composes it.
defaults:
  - /schema/object/object_list@_here_
  - /object@members.cube: cube
  - /object@members.duck: duck
  - /object@members.mug: mug
  - /object@members.teddy: teddy
  - /object@members.lego: lego
  - _self_


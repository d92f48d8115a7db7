# 5 cm cube from pybullet_data.
defaults:
  - /schema/object/urdf_object@_here_
  - _self_

urdf: cube_small.urdf
symmetry: 4        # the same every 90 degrees about its vertical (features=symmetric folds grasp angles by it)

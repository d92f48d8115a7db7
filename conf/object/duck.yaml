# Rubber duck from pybullet_data (convex decomposition); it stands on its bottom only with roll pi/2.
defaults:
  - /schema/object/urdf_object@_here_
  - _self_

urdf: duck_vhacd.urdf
rest_rpy: [1.5707963, 0.0, 0.0]
approach_depth: -0.025   # m past the centre where a grasp stops; 2.5 cm short: label flips under a 1 mm nudge fell from 16 % to 4 % for the PR2

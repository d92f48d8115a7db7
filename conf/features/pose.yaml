# The report's six features: TCP position rel_x, rel_y, rel_z (m) and roll, pitch, yaw (rad), in the
# object frame. Euler angles wrap around at +-pi and lock at pitch +-pi/2; see rotation and grasp.
defaults:
  - /schema/features/pose@_here_
  - _self_

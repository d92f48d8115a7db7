# TCP position (m) and orientation as the first two columns of its rotation matrix, computed from the
# quaternion qx..qw: continuous and unique for every rotation (no wrap-around, no gimbal lock). 9 features.
defaults:
  - /schema/features/rotation@_here_
  - _self_

# A parallel jaw generated from these dimensions alone (no URDF needed): box fingers on a box palm. The URDF is
# written to the asset cache (paths.assets) and kept with the run as gripper.urdf. finger_depth is finger_length; it closes along TCP y.
defaults:
  - /schema/gripper/parallel_jaw@_here_
  - _self_

# rotation's nine, plus the approach direction (3), its angle to the vertical at rest (rad), the TCP's
# distance to the object-frame origin (m), and that origin's offset from the approach line and depth along
# it (m). 16 features.
defaults:
  - /schema/features/grasp@_here_
  - _self_

# One depth view straight down from 0.6 m: the object's top and nothing of its sides.
defaults:
  - /schema/camera/depth@_here_
  - _self_
polar_deg: 0.0

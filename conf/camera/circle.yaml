# Six depth views on a circle 30 degrees from the vertical, 0.6 m from the object, as VGN's: most of its upper
# surface, fused.
defaults:
  - /schema/camera/depth@_here_
  - _self_
count: 6
polar_deg: 30.0

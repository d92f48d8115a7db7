# One depth view from the side, as GIGA's single view: 0.6 m from the object, 60 degrees from the vertical,
# 640 x 480, fx = fy = 540, near 0.1 m, far 2.0 m. camera.noise=dex adds GIGA's noise.
defaults:
  - /schema/camera/depth@_here_
  - _self_

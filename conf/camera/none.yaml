# No camera: a geometry model reads each object's full surface (surfaces/), knowledge no robot has.
defaults:
  - /schema/camera/none@_here_
  - _self_

# VGN-style approaches: along the inward normal at a surface point uniform by area, a uniform roll about it, the
# TCP stopping a random depth past the point. Reads the object's surface mesh at rest.
defaults:
  - /schema/sampler/surface_normal@_here_
  - _self_

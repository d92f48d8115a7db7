# VGN-style approaches: along the inward normal at a surface point uniform by area, a uniform roll about it, the
# TCP stopping a random depth past the point. Reads the object's surface mesh at rest.
defaults:
  - /schema/sampler/surface_normal@_here_
  - _self_

depth_min: 0.0              # m past the surface point where the TCP stops
depth_max: 0.03
polar_max_deg: 90.0         # points whose approach would come from under the ground are drawn again
distance: 0.15              # m, TCP start distance from the surface point
tries: 16                   # points per draw

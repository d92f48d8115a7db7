# VGN-style approaches on the camera's cloud (needs a camera, e.g. camera=side): a cloud point approached along
# its inward normal with a uniform roll, the TCP stopping 0 to 3 cm past it.
defaults:
  - /schema/sampler/view_normal@_here_
  - _self_

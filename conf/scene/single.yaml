# One object alone on the ground: the world of every collection and evaluation.
defaults:
  - /schema/scene/single@_here_
  - _self_

# VGN's packed tables for stage=declutter and collect.tables: scene.objects objects, each standing as modelled at a
# random yaw in the inner half of a scene.workspace square, where it overlaps no other (scene.tries places each; a
# table may hold fewer).
defaults:
  - /schema/scene/packed@_here_
  - _self_

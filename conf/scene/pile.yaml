# VGN's piles for stage=declutter and collect.tables: scene.objects objects dropped one by one in random orientations
# into a box of half the workspace's side, which is then taken away.
defaults:
  - /schema/scene/pile@_here_
  - _self_

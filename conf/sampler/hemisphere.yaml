# Approach directions uniform over a spherical cap above the object; the TCP faces the object centre.
defaults:
  - /schema/sampler/hemisphere@_here_
  - _self_

# grasp's sixteen, plus the TCP position, its x and y axes and the approach direction folded by the
# object's symmetry (object.symmetry: 4 for the cube, which looks the same every 90 degrees about its
# vertical; 1 for the duck, for which nothing is folded): r cos(n a), r sin(n a) of each one's horizontal
# part. 24 features with symmetry > 1.
defaults:
  - /schema/features/symmetric@_here_
  - _self_

symmetry: ${object.symmetry}

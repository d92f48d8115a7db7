# pybullet_data's 1000 procedural objects as one set, split as its diverse-object environment splits them:
# object.split=train (indices not ending in 0, 900), test (ending in 0, 100) or all; object.limit=N for the first N,
# object.indices=[...] for some. Each member is simulated as object=random object.index=I alone would be.
defaults:
  - /schema/object/random_set@_here_
  - _self_

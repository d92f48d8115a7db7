# One of pybullet_data's 1000 procedural objects (random_urdfs/000 to 999): object=random object.index=N. At 0.5
# scale (their middle side is 6 cm or more for 916 of them); rest found by a seeded drop.
defaults:
  - /schema/object/random_urdf@_here_
  - _self_

index: 0             # 0 to 999; a sweep: python run.py -m object=random object.index=0,1,2,3,4
name: random_${.index}      # procedural objects are named by their index, in sets too

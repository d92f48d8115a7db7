# pybullet_data's Stanford bunny (bunny.obj, no URDF) through the mesh import, at 0.04 scale: 3.7 x 5.8 x 7.9 cm.
defaults:
  - mesh
  - _self_
mesh: bunny.obj
scale: 0.04

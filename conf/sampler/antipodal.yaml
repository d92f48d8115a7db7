# Antipodal pairs (Dex-Net, GPD, the BURG toolkit) on the collision hulls: a surface point, a ray into the object
# inside the friction cone to where it leaves the hulls, kept when both normals lie in the cone, the contact axis
# is near horizontal and the pair fits the open hand; the hand closes along the contact axis, its TCP at the
# contacts' midpoint. Reads the gripper's max_opening and closing_axis and the object's collision hulls at rest.
defaults:
  - /schema/sampler/antipodal@_here_
  - _self_

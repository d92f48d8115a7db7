# Antipodal pairs (Dex-Net, GPD, the BURG toolkit) on the collision hulls: a surface point, a ray into the object
# inside the friction cone to where it leaves the hulls, kept when both normals lie in the cone, the contact axis
# is near horizontal and the pair fits the open hand; the hand closes along the contact axis, its TCP at the
# contacts' midpoint. Reads the gripper's max_opening and closing_axis and the object's collision hulls at rest.
defaults:
  - /schema/sampler/antipodal@_here_
  - _self_

friction_coefficient: 0.5   # mu: a cone of atan(0.5) = 26.6 degrees half-angle
axis_tilt_max_deg: 30.0     # deg of the contact axis from horizontal: steeper pinches put a finger under the object
approach_min_deg: -60.0     # deg about the contact axis from the steepest downward approach
approach_max_deg: 60.0
polar_max_deg: 90.0         # no approach from under the ground
distance: 0.15              # m, TCP start distance from the contacts' midpoint
min_contact_height: 0.005   # m: contacts lower than this are under a finger's reach above the ground
tries: 8                    # pairs per draw (a sixth kept on the duck, half on the mug); a draw that keeps none draws again

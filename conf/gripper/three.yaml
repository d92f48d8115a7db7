# graspexp's own three-finger hand (assets/grippers/three_finger.urdf): proximal and distal joints
# on each of three fingers 120 degrees apart. Every joint is driven (URDF mimic joints are ignored).
defaults:
  - /schema/gripper/urdf_gripper@_here_
  - _self_

urdf: grippers/three_finger.urdf
tcp_xyz: [0.0, 0.0, 0.09]            # m, between the distal links with the hand open
tcp_rpy: [0.0, 0.0, 0.0]             # TCP z (approach) along the palm normal
finger_joints:                       # joint: [open, closed] (rad)
  finger_0_proximal_joint: [-0.35, 0.8]
  finger_0_distal_joint: [0.0, 0.8]
  finger_1_proximal_joint: [-0.35, 0.8]
  finger_1_distal_joint: [0.0, 0.8]
  finger_2_proximal_joint: [-0.35, 0.8]
  finger_2_distal_joint: [0.0, 0.8]
finger_force: 1.0                    # N m, motor limit per joint: (unanchored) at 1.5 a 0.01 mm nudge flipped 2 % of cube
                                     # labels and 3 % of duck labels (tips sank into its hull); at 1.0 1.3 % and 0 %
finger_speed: 1.5                    # rad/s
max_opening: 0.111           # m: twice the distance from the TCP axis to the open distal links (ray-measured)
finger_depth: 0.046          # m: the distal links reach 1.9 cm behind the TCP to 2.7 cm past it (measured)
closing_axis: null           # three fingers 120 degrees apart: no single closing axis

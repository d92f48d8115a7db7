# Franka Emika Panda hand (assets/grippers/panda_hand.urdf, pybullet_data's franka_panda meshes): two prismatic
# fingers, 0-0.04 m each, driven together.
defaults:
  - /schema/gripper/urdf_gripper@_here_
  - _self_

urdf: grippers/panda_hand.urdf
tcp_xyz: [0.0, 0.0, 0.1034]          # m from the hand frame (= the flange): franka_description's panda_hand_tcp,
                                     # the pad's centre (pybullet_data's panda.urdf puts its grasp target at 0.105)
tcp_rpy: [0.0, 0.0, 0.0]             # TCP z (approach) along the hand's z; the fingers close along TCP y
finger_joints:                       # joint: [open, closed] (m from the centre to the pad)
  panda_finger_joint1: [0.04, 0.0]
  panda_finger_joint2: [0.04, 0.0]
finger_force: 10.0                   # N per finger; 15 g fingers at 0.1 m/s cannot press harder than ~17 N in PyBullet
finger_speed: 0.1                    # m/s
max_opening: 0.08                    # m between the pads fully open
finger_depth: 0.018                  # m: the rubber pad's length along the approach
closing_axis: [0.0, 1.0, 0.0]

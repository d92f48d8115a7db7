# PR2 parallel-jaw gripper from pybullet_data. Fingertip pads sit 0.275-0.32 m along base +x.
# Its finger position motors settle near 1.6 N m whatever limit above that is set.
defaults:
  - /schema/gripper/urdf_gripper@_here_
  - _self_

urdf: pr2_gripper.urdf
tcp_xyz: [0.30, 0.0, 0.0]            # m, between the fingertip pads
tcp_rpy: [0.0, 1.5707963, 0.0]       # rad: TCP z (approach) along base +x
finger_joints:                       # joint: [open, closed] (rad)
  left_gripper_joint: [0.548, 0.0]
  right_gripper_joint: [0.548, 0.0]
finger_force: 10.0                   # N m, motor limit
finger_speed: 1.0                    # rad/s
max_opening: 0.107           # m between the fingertip pads at the TCP, open (ray-measured in PyBullet)
finger_depth: 0.035          # m: the fingertip links reach 2.3 cm behind the TCP to 1.0 cm past it (measured)
closing_axis: [0.0, 1.0, 0.0]  # the fingers close along TCP y (measured)

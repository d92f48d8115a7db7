# Schunk WSG-50 parallel jaw from pybullet_data's SDF (gripper/wsg50_one_motor_gripper_new_free_base.sdf): two
# prismatic fingers, 15 cm collision boxes; its palm has no collision shape.
defaults:
  - /schema/gripper/sdf_gripper@_here_
  - _self_

sdf: gripper/wsg50_one_motor_gripper_new_free_base.sdf
tcp_xyz: [0.0, 0.0, 0.24]            # m: between the pads, 2.2 cm short of the fingertips (at 0.262)
tcp_rpy: [0.0, 0.0, 1.5707963]       # rad: turned so the fingers close along TCP y
finger_joints:                       # joint: [open, closed] (m; +q closes)
  gripper_left_hinge_joint: [0.0, 0.05]
  gripper_right_hinge_joint: [0.0, 0.05]
finger_force: 20.0                   # N per finger (each finger moves 0.4 kg: no motor saturation)
finger_speed: 0.1                    # m/s
max_opening: 0.104                   # m between the pads at q = 0
finger_depth: 0.15                   # m: the finger boxes are the pads, 15 cm long
closing_axis: [0.0, 1.0, 0.0]

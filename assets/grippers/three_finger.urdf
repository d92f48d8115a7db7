<?xml version="1.0"?>
<!-- Three-finger hand for graspexp: a round palm and three two-link fingers 120 degrees apart.
     The base link frame sits at the palm centre with +z towards the fingers. Each finger closes with
     positive joint angles (axis -y of its mount frame, whose +x points radially outward).
     Collision shapes are primitives; inertias are those of the boxes and cylinder with these masses. -->
<robot name="three_finger_gripper">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="dark"><color rgba="0.25 0.25 0.3 1"/></material>
  <link name="palm">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="2.1583e-04" ixy="0" ixz="0" iyy="2.1583e-04" iyz="0" izz="4.0500e-04"/>
    </inertial>
    <visual><geometry><cylinder radius="0.045" length="0.02"/></geometry><material name="grey"/></visual>
    <collision><geometry><cylinder radius="0.045" length="0.02"/></geometry></collision>
  </link>
  <joint name="finger_0_proximal_joint" type="revolute">
    <parent link="palm"/>
    <child link="finger_0_proximal"/>
    <origin xyz="0.03500 0.00000 0.01" rpy="0 0 0.000000"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.35" upper="1.4" effort="10" velocity="2"/>
  </joint>
  <link name="finger_0_proximal">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="1.3333e-05" ixy="0" ixz="0" iyy="1.3080e-05" iyz="0" izz="2.4133e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.018 0.02 0.06"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.018 0.02 0.06"/></geometry></collision>
  </link>
  <joint name="finger_0_distal_joint" type="revolute">
    <parent link="finger_0_proximal"/>
    <child link="finger_0_distal"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="1.4" effort="10" velocity="2"/>
  </joint>
  <link name="finger_0_distal">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="7.2500e-06" ixy="0" ixz="0" iyy="6.8900e-06" iyz="0" izz="1.6400e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.02 0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.02 0.05"/></geometry></collision>
  </link>
  <joint name="finger_1_proximal_joint" type="revolute">
    <parent link="palm"/>
    <child link="finger_1_proximal"/>
    <origin xyz="-0.01750 0.03031 0.01" rpy="0 0 2.094395"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.35" upper="1.4" effort="10" velocity="2"/>
  </joint>
  <link name="finger_1_proximal">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="1.3333e-05" ixy="0" ixz="0" iyy="1.3080e-05" iyz="0" izz="2.4133e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.018 0.02 0.06"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.018 0.02 0.06"/></geometry></collision>
  </link>
  <joint name="finger_1_distal_joint" type="revolute">
    <parent link="finger_1_proximal"/>
    <child link="finger_1_distal"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="1.4" effort="10" velocity="2"/>
  </joint>
  <link name="finger_1_distal">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="7.2500e-06" ixy="0" ixz="0" iyy="6.8900e-06" iyz="0" izz="1.6400e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.02 0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.02 0.05"/></geometry></collision>
  </link>
  <joint name="finger_2_proximal_joint" type="revolute">
    <parent link="palm"/>
    <child link="finger_2_proximal"/>
    <origin xyz="-0.01750 -0.03031 0.01" rpy="0 0 4.188790"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.35" upper="1.4" effort="10" velocity="2"/>
  </joint>
  <link name="finger_2_proximal">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="1.3333e-05" ixy="0" ixz="0" iyy="1.3080e-05" iyz="0" izz="2.4133e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.018 0.02 0.06"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.018 0.02 0.06"/></geometry></collision>
  </link>
  <joint name="finger_2_distal_joint" type="revolute">
    <parent link="finger_2_proximal"/>
    <child link="finger_2_distal"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="1.4" effort="10" velocity="2"/>
  </joint>
  <link name="finger_2_distal">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="7.2500e-06" ixy="0" ixz="0" iyy="6.8900e-06" iyz="0" izz="1.6400e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.02 0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.02 0.05"/></geometry></collision>
  </link>
</robot>

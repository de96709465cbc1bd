<?xml version="1.0"?>
<robot name="test_hand">
  <link name="palm">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.3"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <collision><geometry><box size="0.08 0.08 0.02"/></geometry></collision>
  </link>
  <link name="mount"/>
  <link name="a1">
    <inertial><origin xyz="0.02 0.001 0" rpy="0.1 0.2 0.3"/><mass value="0.05"/>
      <inertia ixx="2e-6" ixy="1e-7" ixz="0" iyy="8e-6" iyz="0" izz="9e-6"/></inertial>
    <collision><origin xyz="0.02 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.008" length="0.04"/></geometry></collision>
  </link>
  <link name="a2">
    <inertial><origin xyz="0.015 0 0"/><mass value="0.04"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="5e-6" iyz="0" izz="5e-6"/></inertial>
    <collision><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <link name="a3">
    <inertial><origin xyz="0.01 0 0.002"/><mass value="0.03"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="3e-6" iyz="0" izz="3e-6"/></inertial>
  </link>
  <link name="a_tip"/>
  <link name="b1">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.02"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <link name="b2">
    <inertial><origin xyz="0.02 0 0"/><mass value="0.05"/>
      <inertia ixx="2e-6" ixy="0" ixz="1e-7" iyy="7e-6" iyz="0" izz="7e-6"/></inertial>
    <collision><origin xyz="0.02 0 0" rpy="0 1.5707963 0"/><geometry><capsule radius="0.007" length="0.03"/></geometry></collision>
  </link>
  <link name="b3">
    <inertial><origin xyz="0.012 0 0"/><mass value="0.03"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="4e-6" iyz="0" izz="4e-6"/></inertial>
  </link>
  <link name="wrist_cam">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial>
  </link>
  <joint name="palm_mount" type="fixed">
    <parent link="palm"/><child link="mount"/>
    <origin xyz="0.03 0.01 0.01" rpy="0.2 -0.1 0.4"/>
  </joint>
  <joint name="a_j1" type="revolute">
    <parent link="mount"/><child link="a1"/>
    <origin xyz="0 0 0.01" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="a_j2" type="revolute">
    <parent link="a1"/><child link="a2"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <joint name="a_j3" type="revolute">
    <parent link="a2"/><child link="a3"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.5" effort="1" velocity="1"/>
    <mimic joint="a_j2" multiplier="0.7" offset="0.1"/>
  </joint>
  <joint name="a_tipj" type="fixed">
    <parent link="a3"/><child link="a_tip"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="b_slide" type="prismatic">
    <parent link="palm"/><child link="b1"/>
    <origin xyz="-0.03 0 0.01" rpy="0 0 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="0" upper="0.02" effort="10" velocity="1"/>
  </joint>
  <joint name="b_j2" type="continuous">
    <parent link="b1"/><child link="b2"/>
    <origin xyz="0 0 0.02" rpy="0 0 3.14159"/><axis xyz="1 1 0"/>
  </joint>
  <joint name="b_j3" type="revolute">
    <parent link="b2"/><child link="b3"/>
    <origin xyz="0.04 0 0" rpy="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="cam_tilt" type="revolute">
    <parent link="palm"/><child link="wrist_cam"/>
    <origin xyz="0 -0.03 0.02"/><axis xyz="1 0 0"/>
    <limit lower="0.2" upper="0.5" effort="1" velocity="1"/>
  </joint>
</robot>

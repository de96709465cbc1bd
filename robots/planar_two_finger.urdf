<?xml version="1.0"?>
<!-- R1 planar two-finger hand (graspsynth SPEC section 5), made by the graspsynth project.
     Fixed-base palm (0.03 x 0.01 rectangle centred at the base centre); two planar
     2-link fingers, links 0.05 m, 0.025 kg uniform rods; joint 1 of finger 1 at
     (-0.005, 0.005), of finger 2 at (0.005, 0.005); joint limits of the paper.
     Joint angles are absolute from the palm x axis for joint 1, relative for joint 2. -->
<robot name="planar_two_finger">
  <link name="palm">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.01 0.01"/></geometry>
    </collision>
  </link>
  <link name="f1_link1">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.025"/>
      <!-- uniform rod along x: I = m l^2 / 12 about the centre -->
      <inertia ixx="0" ixy="0" ixz="0" iyy="5.208333333e-06" iyz="0" izz="5.208333333e-06"/>
    </inertial>
    <collision>
      <!-- zero-thickness segment from the joint to the link end -->
      <origin xyz="0.025 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0" length="0.05"/></geometry>
    </collision>
  </link>
  <link name="f1_link2">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.025"/>
      <!-- uniform rod along x: I = m l^2 / 12 about the centre -->
      <inertia ixx="0" ixy="0" ixz="0" iyy="5.208333333e-06" iyz="0" izz="5.208333333e-06"/>
    </inertial>
    <collision>
      <!-- zero-thickness segment from the joint to the link end -->
      <origin xyz="0.025 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0" length="0.05"/></geometry>
    </collision>
  </link>
  <link name="f2_link1">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.025"/>
      <!-- uniform rod along x: I = m l^2 / 12 about the centre -->
      <inertia ixx="0" ixy="0" ixz="0" iyy="5.208333333e-06" iyz="0" izz="5.208333333e-06"/>
    </inertial>
    <collision>
      <!-- zero-thickness segment from the joint to the link end -->
      <origin xyz="0.025 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0" length="0.05"/></geometry>
    </collision>
  </link>
  <link name="f2_link2">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.025"/>
      <!-- uniform rod along x: I = m l^2 / 12 about the centre -->
      <inertia ixx="0" ixy="0" ixz="0" iyy="5.208333333e-06" iyz="0" izz="5.208333333e-06"/>
    </inertial>
    <collision>
      <!-- zero-thickness segment from the joint to the link end -->
      <origin xyz="0.025 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0" length="0.05"/></geometry>
    </collision>
  </link>
  <joint name="f1_joint1" type="revolute">
    <parent link="palm"/>
    <child link="f1_link1"/>
    <origin xyz="-0.005 0.005 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="1.5707963267948966" upper="3.141592653589793" effort="10" velocity="10"/>
  </joint>
  <joint name="f1_joint2" type="revolute">
    <parent link="f1_link1"/>
    <child link="f1_link2"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="0" effort="10" velocity="10"/>
  </joint>
  <joint name="f2_joint1" type="revolute">
    <parent link="palm"/>
    <child link="f2_link1"/>
    <origin xyz="0.005 0.005 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.5707963267948966" effort="10" velocity="10"/>
  </joint>
  <joint name="f2_joint2" type="revolute">
    <parent link="f2_link1"/>
    <child link="f2_link2"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="3.141592653589793" effort="10" velocity="10"/>
  </joint>
</robot>

<?xml version="1.0"?>
<!--
  ABB IRB 120 with the suturing tool: holder at tool0, locking Castroviejo
  needle driver, and the jaw frame D where the needle is grasped.

  Kinematics: ABB IRB 120 product specification / ROS-Industrial
  abb_irb120_support (joint origins, axes, limits, speeds; see DESIGN.md §5).
  Geometry and inertials are simplified envelopes written for octsuture.

  Collision convention (read by octsuture's core): <box> and <sphere> are
  taken as they are; a <cylinder> of length L and radius r is read as the
  capsule around its axis segment of length L (the cylinder plus two
  hemispherical caps), which contains the cylinder.

  Frames: base_link = W, tool0 = E (z along joint 6's axis, out of the
  flange), driver_jaw = D (origin at the middle of the jaws' gripping face,
  z along the driver; the needle's rotation axis lies on E's z axis when the
  needle is grasped at its nominal place).
-->
<robot name="irb120_suturing">
  <mujoco>
    <compiler fusestatic="false" discardvisual="true" angle="radian"/>
  </mujoco>

  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="6.2"/>
      <inertia ixx="0.0300" ixy="0" ixz="0" iyy="0.0300" iyz="0" izz="0.0335"/></inertial>
    <collision name="base"><origin xyz="0 0 0.05"/><geometry><box size="0.18 0.18 0.10"/></geometry></collision>
  </link>
  <link name="link_1">
    <inertial><origin xyz="0 0 0.20"/><mass value="3.067"/>
      <inertia ixx="0.0142" ixy="0" ixz="0" iyy="0.0144" iyz="0" izz="0.0104"/></inertial>
    <collision name="column"><origin xyz="0 0 0.20"/><geometry><cylinder radius="0.075" length="0.12"/></geometry></collision>
  </link>
  <link name="link_2">
    <inertial><origin xyz="0 0 0.135"/><mass value="3.909"/>
      <inertia ixx="0.0603" ixy="0" ixz="0" iyy="0.0416" iyz="0" izz="0.0259"/></inertial>
    <collision name="upper_arm"><origin xyz="0 0 0.135"/><geometry><cylinder radius="0.05" length="0.27"/></geometry></collision>
  </link>
  <link name="link_3">
    <inertial><origin xyz="0.01 0 0.035"/><mass value="2.944"/>
      <inertia ixx="0.00835" ixy="0" ixz="0" iyy="0.00835" iyz="0" izz="0.00835"/></inertial>
    <collision name="elbow"><origin xyz="0 0 0.035" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.045" length="0.06"/></geometry></collision>
  </link>
  <link name="link_4">
    <inertial><origin xyz="0.16 0 0"/><mass value="1.328"/>
      <inertia ixx="0.00257" ixy="0" ixz="0" iyy="0.00400" iyz="0" izz="0.00537"/></inertial>
    <collision name="forearm"><origin xyz="0.16 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.14"/></geometry></collision>
  </link>
  <link name="link_5">
    <inertial><origin xyz="0 0 0"/><mass value="0.546"/>
      <inertia ixx="0.000342" ixy="0" ixz="0" iyy="0.000281" iyz="0" izz="0.000342"/></inertial>
    <collision name="wrist"><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.035" length="0.06"/></geometry></collision>
  </link>
  <link name="link_6">
    <inertial><origin xyz="-0.005 0 0"/><mass value="0.137"/>
      <inertia ixx="0.0000457" ixy="0" ixz="0" iyy="0.0000282" iyz="0" izz="0.0000282"/></inertial>
    <collision name="flange"><origin xyz="-0.005 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.025" length="0.01"/></geometry></collision>
  </link>
  <link name="tool0"/>

  <!-- holder: an adapter on the flange and a collar that clamps the driver's shanks -->
  <link name="holder">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.08"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00001"/></inertial>
    <collision name="adapter"><origin xyz="0 0 0.0225"/><geometry><cylinder radius="0.015" length="0.035"/></geometry></collision>
    <collision name="collar"><origin xyz="0 -0.00414 0.048"/><geometry><cylinder radius="0.007" length="0.016"/></geometry></collision>
  </link>
  <!-- locking Castroviejo needle driver: two shanks, the lock, the jaws -->
  <link name="driver">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.03"/>
      <inertia ixx="0.00003" ixy="0" ixz="0" iyy="0.00003" iyz="0" izz="0.000001"/></inertial>
    <collision name="shank_a"><origin xyz="0.0022 0 0.0475"/><geometry><cylinder radius="0.0014" length="0.095"/></geometry></collision>
    <collision name="shank_b"><origin xyz="-0.0022 0 0.0475"/><geometry><cylinder radius="0.0014" length="0.095"/></geometry></collision>
    <collision name="lock"><origin xyz="0 0 0.02" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.0015" length="0.008"/></geometry></collision>
    <collision name="jaws"><origin xyz="0 0 0.1065"/><geometry><cylinder radius="0.0006" length="0.023"/></geometry></collision>
  </link>
  <link name="driver_jaw"/>

  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.87979326579" upper="2.87979326579" effort="100" velocity="4.36332312999"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0 0.29" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.91986217719" upper="1.91986217719" effort="100" velocity="4.36332312999"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 0 0.27" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.91986217719" upper="1.22173047640" effort="100" velocity="4.36332312999"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0 0 0.07" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.79252680320" upper="2.79252680320" effort="100" velocity="5.58505360638"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0.302 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="100" velocity="5.58505360638"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0.072 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-6.98131700798" upper="6.98131700798" effort="100" velocity="7.33038285838"/>
  </joint>
  <joint name="joint_6-tool0" type="fixed">
    <parent link="link_6"/><child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <joint name="tool0-holder" type="fixed">
    <parent link="tool0"/><child link="holder"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="holder-driver" type="fixed">
    <parent link="holder"/><child link="driver"/>
    <origin xyz="0 -0.00414 0.040" rpy="0 0 0"/>
  </joint>
  <joint name="driver-jaw" type="fixed">
    <parent link="driver"/><child link="driver_jaw"/>
    <origin xyz="0 0 0.115" rpy="0 0 0"/>
  </joint>
</robot>

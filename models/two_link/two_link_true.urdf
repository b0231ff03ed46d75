<?xml version="1.0"?>
<!-- Planar two-link elbow arm (Spong, Hutchinson & Vidyasagar, Robot Modeling and Control)
     in the vertical x-z plane. Joint axes (0,-1,0): q = 0 puts both links along +x,
     positive q raises the link toward +z (gravity is -z).
     TRUE (mismatched) plant: m1 = 1.3, m2 = 1.4 kg, lc1 = 0.55, lc2 = 0.6 m,
     I = m l^2/12 with the new masses, 0.5 kg tip payload (solid sphere r = 0.05),
     joint damping 0.5 N m s/rad. Kinematics identical to the nominal model.
     See docs/models.md. -->
<robot name="two_link_true" xmlns:drake="http://drake.mit.edu">
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <material name="red"><color rgba="0.8 0.1 0.1 1"/></material>

  <link name="base">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.1"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="link1">
    <!-- uniform rod along +x: izz about the com around the joint axis (y) is m l^2/12 -->
    <inertial>
      <origin xyz="0.55 0 0" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.1083333333333333" iyz="0" izz="0.1083333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="1.0"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.28" upper="6.28" effort="200" velocity="10"/>
    <dynamics damping="0.5"/>
  </joint>

  <link name="link2">
    <!-- uniform rod along +x: izz about the com around the joint axis (y) is m l^2/12 -->
    <inertial>
      <origin xyz="0.6 0 0" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.1166666666666667" iyz="0" izz="0.1166666666666667"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="1.0"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="1.0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.28" upper="6.28" effort="200" velocity="10"/>
    <dynamics damping="0.5"/>
  </joint>

  <!-- unmodelled tip payload: solid sphere, I = 2/5 m r^2 -->
  <link name="payload">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="red"/>
    </visual>
  </link>

  <joint name="payload_weld" type="fixed">
    <parent link="link2"/>
    <child link="payload"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
  </joint>

  <transmission name="joint1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="joint1_motor">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="joint2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="joint2_motor">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
</robot>

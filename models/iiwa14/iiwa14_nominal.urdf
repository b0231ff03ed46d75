<?xml version="1.0"?>
<!-- Seven-joint arm with the KUKA LBR iiwa 14 parameters.
     Values (joint origins, masses, coms, inertias, limits, rotor inertias, gear ratios)
     transcribed from Drake's iiwa14 model, package://drake_models/iiwa_description/urdf/iiwa14_no_collision.urdf,
     i.e. github.com/RobotLocomotion/models iiwa_description/urdf/iiwa14_no_collision.urdf at commit
     deee02d4d79937e112cb428e638e7ee44d51305f (the drake_models commit drake 1.51.1 pins); file written independently.
     Reflected rotor inertia gear_ratio^2 * rotor_inertia is added by Drake to the
     mass-matrix diagonal.
     NOMINAL plant: source values, joint damping 0.5.
     See docs/models.md. -->
<robot name="iiwa14_nominal" xmlns:drake="http://drake.mit.edu">
  <material name="grey"><color rgba="0.4 0.4 0.4 1"/></material>
  <material name="orange"><color rgba="1.0 0.423529411765 0.0392156862745 1"/></material>
  <material name="red"><color rgba="0.8 0.1 0.1 1"/></material>

  <joint name="iiwa_base_weld" type="fixed">
    <parent link="world"/>
    <child link="iiwa_link_0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="-0.1 0 0.07" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1575"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.08"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" effort="320" velocity="1.483"/>
    <dynamics damping="0.5"/>
  </joint>

  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0 -0.03 0.12" rpy="0 0 0"/>
      <mass value="5.76"/>
      <inertia ixx="0.033" ixy="0" ixz="0" iyy="0.0333" iyz="0" izz="0.0123"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2025"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.094" upper="2.094" effort="320" velocity="1.483"/>
    <dynamics damping="0.5"/>
  </joint>

  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0.0003 0.059 0.042" rpy="0 0 0"/>
      <mass value="6.35"/>
      <inertia ixx="0.0305" ixy="0" ixz="0" iyy="0.011" iyz="0" izz="0.0304"/>
    </inertial>
    <visual>
      <origin xyz="0 0.10225 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2045"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" effort="176" velocity="1.745"/>
    <dynamics damping="0.5"/>
  </joint>

  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0 0.03 0.13" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.0238" iyz="0" izz="0.0076"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2155"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.094" upper="2.094" effort="176" velocity="1.309"/>
    <dynamics damping="0.5"/>
  </joint>

  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0 0.067 0.034" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.017" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.0164"/>
    </inertial>
    <visual>
      <origin xyz="0 0.09225 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1845"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" effort="110" velocity="2.269"/>
    <dynamics damping="0.5"/>
  </joint>

  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0.0001 0.021 0.076" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.0087" iyz="0" izz="0.00449"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2155"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.094" upper="2.094" effort="40" velocity="2.356"/>
    <dynamics damping="0.5"/>
  </joint>

  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0 0.0006 0.0004" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.0049" ixy="0" ixz="0" iyy="0.0047" iyz="0" izz="0.0036"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0405 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.081"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.054" upper="3.054" effort="40" velocity="2.356"/>
    <dynamics damping="0.5"/>
  </joint>

  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.045"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <!-- end-effector frame: massless (no inertial), welded to link 7 -->
  <link name="iiwa_link_ee"/>

  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>

  <transmission name="iiwa_transmission_1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_1">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="iiwa_joint_1_motor">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="1.321e-4"/>
      <drake:gear_ratio value="160"/>
    </actuator>
  </transmission>
  <transmission name="iiwa_transmission_2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_2">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="iiwa_joint_2_motor">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="1.321e-4"/>
      <drake:gear_ratio value="160"/>
    </actuator>
  </transmission>
  <transmission name="iiwa_transmission_3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_3">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="iiwa_joint_3_motor">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="1.321e-4"/>
      <drake:gear_ratio value="160"/>
    </actuator>
  </transmission>
  <transmission name="iiwa_transmission_4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_4">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="iiwa_joint_4_motor">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="1.321e-4"/>
      <drake:gear_ratio value="160"/>
    </actuator>
  </transmission>
  <transmission name="iiwa_transmission_5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_5">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="iiwa_joint_5_motor">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="1.321e-4"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="iiwa_transmission_6">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_6">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="iiwa_joint_6_motor">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="4.54e-5"/>
      <drake:gear_ratio value="160"/>
    </actuator>
  </transmission>
  <transmission name="iiwa_transmission_7">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_7">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="iiwa_joint_7_motor">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="4.54e-5"/>
      <drake:gear_ratio value="160"/>
    </actuator>
  </transmission>
</robot>

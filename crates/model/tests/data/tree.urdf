<?xml version="1.0"?>
<!--
  tree.urdf: synthetic test robot for the tdectl URDF loader (not a real robot).

  It exercises what a general URDF loader must handle:
    * a branching kinematic tree: link "upper" has two children
        branch A: upper -elbow-> fore =fore_fixed=> fore_ext -wrist-> wrist_link -roll-> hand =tool_joint=> tool
        branch B: upper -slider-> slide =slide_fixed_a=> slide_ext =slide_fixed_b=> slide_ext2
                  -knuckle-> knuckle_link -finger-> finger_link
    * 7 movable joints: revolute (axis-aligned, and non-axis-aligned with NON-UNIT axes that
      must be normalized: elbow "1 2 -0.5", finger "0.3 -0.4 1.2"), one prismatic with a
      non-unit axis (slider "0 3 4"), one continuous with a negative axis (wrist "0 -1 0"),
      and one joint without an <axis> element (knuckle: URDF default axis 1 0 0);
    * fixed joints in the middle of a chain whose child links carry their own inertials
      (fore_ext; slide_ext and slide_ext2, two fixed joints in a row); these must be merged
      into the moving body of the nearest movable ancestor joint;
    * joint origins with non-zero rpy; inertials with non-zero origin rpy and non-zero
      products of inertia (all tensors positive definite and satisfying the triangle
      inequality on their principal moments);
    * an inertial on the fixed root link (has no effect on the dynamics);
    * armature via Drake transmissions on two joints: elbow (rotor 0.05, gear ratio 2.5,
      reflected 0.3125) and wrist (rotor 0.01, no gear_ratio element, so gear ratio 1);
    * tool frame "tool" on a fixed joint at the end of branch A.

  IMPORTANT: the <joint> elements are deliberately NOT in topological order. The project's
  joint order is the document order of the movable joints:
      finger, elbow, slider, shoulder, wrist, knuckle, roll
-->
<robot name="tree" xmlns:drake="http://drake.mit.edu">

  <link name="root">
    <!-- fixed base: this inertial must not change the dynamics -->
    <inertial>
      <origin xyz="0.05 0 0.03" rpy="0 0 0.3"/>
      <mass value="3.0"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.04"/>
    </inertial>
  </link>

  <joint name="finger" type="revolute">
    <parent link="knuckle_link"/>
    <child link="finger_link"/>
    <origin xyz="0.05 0.01 0.12" rpy="0.2 -0.1 0.4"/>
    <axis xyz="0.3 -0.4 1.2"/>
    <limit lower="-0.5" upper="1.5" velocity="3.0" effort="5.0"/>
    <dynamics damping="0.01" friction="0.02"/>
  </joint>

  <link name="upper">
    <inertial>
      <origin xyz="0.01 -0.02 0.15" rpy="0.1 -0.2 0.3"/>
      <mass value="2.0"/>
      <inertia ixx="0.02" ixy="0.001" ixz="-0.0005" iyy="0.022" iyz="0.0008" izz="0.008"/>
    </inertial>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper"/>
    <child link="fore"/>
    <origin xyz="0.02 -0.03 0.35" rpy="0.3 0.1 -0.2"/>
    <axis xyz="1 2 -0.5"/>
    <limit lower="-2.0" upper="1.8" velocity="2.5" effort="50.0"/>
    <dynamics damping="0.5" friction="0.3"/>
  </joint>

  <link name="tool"/>

  <joint name="tool_joint" type="fixed">
    <parent link="hand"/>
    <child link="tool"/>
    <origin xyz="0.01 0.02 0.08" rpy="0 0.5 0.25"/>
  </joint>

  <link name="fore">
    <inertial>
      <origin xyz="0 0.01 0.1" rpy="-0.3 0.25 0.05"/>
      <mass value="1.5"/>
      <inertia ixx="0.012" ixy="-0.0007" ixz="0.0004" iyy="0.011" iyz="-0.0006" izz="0.004"/>
    </inertial>
  </link>

  <joint name="slider" type="prismatic">
    <parent link="upper"/>
    <child link="slide"/>
    <origin xyz="0.1 0 0.15" rpy="-0.4 0 0.3"/>
    <axis xyz="0 3 4"/>
    <limit lower="-0.1" upper="0.25" velocity="0.5" effort="150.0"/>
    <dynamics damping="5.0" friction="2.0"/>
  </joint>

  <link name="hand">
    <inertial>
      <origin xyz="0.01 0.01 0.03" rpy="0.7 -0.5 0.2"/>
      <mass value="0.4"/>
      <inertia ixx="0.0006" ixy="-0.00005" ixz="0.00004" iyy="0.0007" iyz="0.00003" izz="0.0005"/>
    </inertial>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="root"/>
    <child link="upper"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="2.0" effort="80.0"/>
  </joint>

  <joint name="wrist" type="continuous">
    <parent link="fore_ext"/>
    <child link="wrist_link"/>
    <origin xyz="0 0 0.08" rpy="0 0 0.5"/>
    <axis xyz="0 -1 0"/>
    <limit velocity="4.0" effort="20.0"/>
  </joint>

  <link name="fore_ext">
    <!-- carried by fixed joint fore_fixed: merged into the body of joint "elbow" -->
    <inertial>
      <origin xyz="0.02 0 0.05" rpy="0.5 0.4 -0.6"/>
      <mass value="0.7"/>
      <inertia ixx="0.003" ixy="0.0002" ixz="-0.0003" iyy="0.0025" iyz="0.0001" izz="0.0018"/>
    </inertial>
  </link>

  <joint name="fore_fixed" type="fixed">
    <parent link="fore"/>
    <child link="fore_ext"/>
    <origin xyz="0 0 0.2" rpy="0.1 0.2 0.3"/>
  </joint>

  <link name="wrist_link">
    <inertial>
      <origin xyz="0 -0.01 0.04" rpy="0 0.3 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0012" ixy="0.0001" ixz="0.00005" iyy="0.001" iyz="-0.00008" izz="0.0008"/>
    </inertial>
  </link>

  <joint name="knuckle" type="revolute">
    <parent link="slide_ext2"/>
    <child link="knuckle_link"/>
    <origin xyz="0 0.04 0.03" rpy="0 -0.6 0.2"/>
    <!-- no <axis> element: the URDF default axis is 1 0 0 -->
    <limit lower="-1.5" upper="1.0" velocity="3.0" effort="10.0"/>
  </joint>

  <link name="slide">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0.2 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.004" ixy="0.0003" ixz="0" iyy="0.005" iyz="-0.0002" izz="0.003"/>
    </inertial>
  </link>

  <joint name="slide_fixed_a" type="fixed">
    <parent link="slide"/>
    <child link="slide_ext"/>
    <origin xyz="0 0 0.1" rpy="0.3 0 0"/>
  </joint>

  <link name="slide_ext">
    <!-- carried by fixed joint slide_fixed_a: merged into the body of joint "slider" -->
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0.8"/>
      <mass value="0.3"/>
      <inertia ixx="0.0004" ixy="0.00005" ixz="-0.00002" iyy="0.0005" iyz="0.00003" izz="0.0006"/>
    </inertial>
  </link>

  <joint name="roll" type="revolute">
    <parent link="wrist_link"/>
    <child link="hand"/>
    <origin xyz="0 0 0.07" rpy="1.2 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="4.0" effort="15.0"/>
  </joint>

  <joint name="slide_fixed_b" type="fixed">
    <parent link="slide_ext"/>
    <child link="slide_ext2"/>
    <origin xyz="0.05 0 0.02" rpy="0 0.4 -0.3"/>
  </joint>

  <link name="slide_ext2">
    <!-- second fixed joint in a row (slide_fixed_b): also merged into the body of "slider" -->
    <inertial>
      <origin xyz="0 0.02 0.01" rpy="-0.2 0.6 0.1"/>
      <mass value="0.25"/>
      <inertia ixx="0.0003" ixy="0" ixz="0.00002" iyy="0.00025" iyz="0.00001" izz="0.0002"/>
    </inertial>
  </link>

  <link name="knuckle_link">
    <inertial>
      <origin xyz="0.02 0 0.06" rpy="0.15 0.25 0.35"/>
      <mass value="0.5"/>
      <inertia ixx="0.0009" ixy="0.00006" ixz="-0.00004" iyy="0.0008" iyz="0.00005" izz="0.0004"/>
    </inertial>
  </link>

  <link name="finger_link">
    <inertial>
      <origin xyz="0 0.005 0.04" rpy="-0.1 0.2 -0.3"/>
      <mass value="0.2"/>
      <inertia ixx="0.0002" ixy="-0.00001" ixz="0.00002" iyy="0.00018" iyz="0.000015" izz="0.00006"/>
    </inertial>
  </link>

  <transmission name="elbow_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="elbow_motor">
      <drake:rotor_inertia value="0.05"/>
      <drake:gear_ratio value="2.5"/>
    </actuator>
  </transmission>

  <transmission name="wrist_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="wrist_motor">
      <!-- no drake:gear_ratio element: gear ratio defaults to 1 -->
      <drake:rotor_inertia value="0.01"/>
    </actuator>
  </transmission>
</robot>

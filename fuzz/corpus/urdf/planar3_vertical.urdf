<?xml version="1.0"?>
<!--
  planar3_vertical: 3-DoF planar revolute arm (tdectl test/demo robot).

  The arm moves in a VERTICAL plane: the origin of joint j1 is rotated by
  rpy = (pi/2, 0, 0), so every joint axis is along world -y and gravity
  (world -z) acts in the plane of motion.

  NOTE: these parameters are the tdectl project's own plausible choice. The
  dissertation's identified model of the real LSR TUM arm is not published;
  the values below were chosen to be physically plausible and to satisfy the
  dissertation's TDE tuning condition.

  Links: length l = 0.3 m each, pointing along their local +x; masses
  [1.0, 0.8, 0.5] kg; COM at mid-link (0.15 0 0). Each link is modelled as a
  thin rod of radius r = 0.02 m: inertia about the COM
  izz = iyy = m*l^2/12, ixx = m*r^2/2, products of inertia zero. Only izz
  matters for planar motion.
  Joint friction (<dynamics>): viscous damping [1.5, 1.0, 0.5] N*m*s/rad,
  Coulomb friction [1.2, 0.8, 0.4] N*m.
  Rotor inertia [0.04, 0.03, 0.02] kg*m^2 with gear ratio 1 (Drake URDF
  transmission convention; reflected armature = rotor_inertia * gear_ratio^2).
  Limits: position +-150 deg, velocity 100 deg/s, effort 10 N*m.
  Tool frame: link "ee" on fixed joint "ee_joint" at the tip of link3.
-->
<robot name="planar3_vertical" xmlns:drake="http://drake.mit.edu">
  <link name="base"/>

  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" velocity="1.7453292519943295" effort="10"/>
    <dynamics damping="1.5" friction="1.2"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <!-- thin rod, l = 0.3 m, r = 0.02 m: izz = iyy = m*l^2/12, ixx = m*r^2/2 -->
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/>
    </inertial>
  </link>

  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" velocity="1.7453292519943295" effort="10"/>
    <dynamics damping="1.0" friction="0.8"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <!-- thin rod, l = 0.3 m, r = 0.02 m: izz = iyy = m*l^2/12, ixx = m*r^2/2 -->
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
  </link>

  <joint name="j3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" velocity="1.7453292519943295" effort="10"/>
    <dynamics damping="0.5" friction="0.4"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <!-- thin rod, l = 0.3 m, r = 0.02 m: izz = iyy = m*l^2/12, ixx = m*r^2/2 -->
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.00375" iyz="0" izz="0.00375"/>
    </inertial>
  </link>

  <joint name="ee_joint" type="fixed">
    <parent link="link3"/>
    <child link="ee"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>

  <link name="ee"/>

  <transmission name="j1_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j1">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="j1_motor">
      <drake:rotor_inertia value="0.04"/>
      <drake:gear_ratio value="1.0"/>
    </actuator>
  </transmission>

  <transmission name="j2_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j2">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="j2_motor">
      <drake:rotor_inertia value="0.03"/>
      <drake:gear_ratio value="1.0"/>
    </actuator>
  </transmission>

  <transmission name="j3_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j3">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="j3_motor">
      <drake:rotor_inertia value="0.02"/>
      <drake:gear_ratio value="1.0"/>
    </actuator>
  </transmission>
</robot>

<?xml version="1.0"?>
<!-- arm.urdf.xacro written out by hand (tests/spec/test_xacro.py), with payload 0.5 kg, no
     prefix and the flange: each number is the double that the xacro expression gives in
     Python (written as repr prints it), e.g. radians(150) = 2.6179938779914944 and
     0.4 * 3 / 4 = 0.30000000000000004. Cylinder inertias: ixx = iyy = m (3 r^2 + L^2) / 12,
     izz = m r^2 / 2. Visuals are left out: impgen does not read them. -->
<robot name="xarm">
  <link name="base"/>
  <link name="shoulder_link">  <!-- m 3.0, L 0.1, r 0.06 -->
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.005200000000000001" iyy="0.005200000000000001" izz="0.0054"
               ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <link name="upper_arm">  <!-- m 2.0, L 0.4, r 0.04 -->
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.02746666666666667" iyy="0.02746666666666667" izz="0.0016"
               ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <link name="forearm">  <!-- m 1.0 + 0.5, L 0.30000000000000004, r 0.03 -->
    <inertial>
      <origin xyz="0 0 0.15000000000000002" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.011587500000000002" iyy="0.011587500000000002" izz="0.000675"
               ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="pan" type="revolute">
    <parent link="base"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="50" velocity="2.0"/>
    <dynamics damping="0.1" friction="0.025"/>
  </joint>
  <joint name="lift" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="50" velocity="2.0"/>
    <dynamics damping="0.1" friction="0.025"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 0.4" rpy="0 0.17453292519943295 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" effort="50" velocity="2.0"/>
    <dynamics damping="0.1" friction="0.025"/>
  </joint>
  <link name="flange">  <!-- a disc: m 0.2, r 0.05 -->
    <inertial>
      <mass value="0.2"/>
      <inertia ixx="0.00012500000000000003" iyy="0.00012500000000000003"
               izz="0.00025000000000000006" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="forearm"/>
    <child link="flange"/>
    <origin xyz="0 0 0.30000000000000004" rpy="3.141592653589793 0 0"/>
  </joint>
</robot>

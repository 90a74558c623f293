<?xml version="1.0"?>
<!-- impgen's xacro test arm (tests/spec/test_xacro.py): three revolute joints and a fixed
     flange, written across four files (this one and xarm_description/urdf/) to use
     $(arg ...), $(find ...), package://, includes, properties, math, macros with default
     and block parameters, and xacro:if. arm_flat.urdf is the same arm written out by
     hand; arm.yaml and arm_flat.yaml compile them to the same C. -->
<robot name="xarm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="prefix" default=""/>
  <xacro:arg name="flange" default="true"/>
  <xacro:include filename="$(find xarm_description)/urdf/link.xacro"/>
  <xacro:include filename="package://xarm_description/urdf/joint.xacro"/>

  <xacro:property name="prefix" value="$(arg prefix)"/>
  <xacro:property name="upper" value="0.4"/>
  <xacro:property name="fore" value="${upper * 3 / 4}"/>

  <link name="${prefix}base">
    <visual>
      <geometry><mesh filename="$(find xarm_description)/meshes/base.stl"/></geometry>
    </visual>
  </link>
  <xacro:xarm_link name="${prefix}shoulder_link" mass="3.0" length="0.1" radius="0.06"/>
  <xacro:xarm_link name="${prefix}upper_arm" mass="2.0" length="${upper}" radius="0.04"/>
  <!-- the payload (kg) is carried by the forearm: a required argument, no default -->
  <xacro:xarm_link name="${prefix}forearm" mass="${1.0 + $(arg payload)}" length="${fore}"
                   radius="0.03"/>

  <xacro:xarm_joint name="${prefix}pan" parent="${prefix}base" child="${prefix}shoulder_link">
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </xacro:xarm_joint>
  <xacro:xarm_joint name="${prefix}lift" parent="${prefix}shoulder_link"
                    child="${prefix}upper_arm" axis="0 1 0" lower="${-pi/2}" upper="${pi/2}">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </xacro:xarm_joint>
  <xacro:xarm_joint name="${prefix}elbow" parent="${prefix}upper_arm" child="${prefix}forearm"
                    axis="0 1 0" lower="${radians(-150)}" upper="${radians(150)}">
    <origin xyz="0 0 ${upper}" rpy="0 ${radians(10)} 0"/>
  </xacro:xarm_joint>

  <xacro:if value="$(arg flange)">
    <link name="${prefix}flange">
      <inertial>
        <mass value="0.2"/>
        <inertia ixx="${0.2 * 0.05**2 / 4}" iyy="${0.2 * 0.05**2 / 4}" izz="${0.2 * 0.05**2 / 2}"
                 ixy="0" ixz="0" iyz="0"/>
      </inertial>
    </link>
    <joint name="${prefix}flange_joint" type="fixed">
      <parent link="${prefix}forearm"/>
      <child link="${prefix}flange"/>
      <origin xyz="0 0 ${fore}" rpy="${pi} 0 0"/>
    </joint>
  </xacro:if>
</robot>

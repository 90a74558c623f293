<?xml version="1.0"?>
<!-- xarm_link: a solid cylinder of mass `mass` (kg), length `length` and radius `radius`
     (m) along its link's z axis, from the link's origin. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="common.xacro"/>
  <xacro:macro name="xarm_link" params="name mass length radius">
    <link name="${name}">
      <inertial>
        <origin xyz="0 0 ${length / 2}" rpy="0 0 0"/>
        <mass value="${mass}"/>
        <inertia ixx="${mass * (3 * radius**2 + length**2) / 12}"
                 iyy="${mass * (3 * radius**2 + length**2) / 12}"
                 izz="${mass * radius**2 / 2}" ixy="0" ixz="0" iyz="0"/>
      </inertial>
      <visual>
        <geometry><mesh filename="package://xarm_description/meshes/${name}.stl"/></geometry>
      </visual>
    </link>
  </xacro:macro>
</robot>

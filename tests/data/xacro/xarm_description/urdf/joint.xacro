<?xml version="1.0"?>
<!-- xarm_joint: a revolute joint placed by its block parameter <origin>. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="xarm_joint"
               params="name parent child axis:='0 0 1' lower:=${-pi} upper:=${pi} *origin">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <xacro:insert_block name="origin"/>
      <axis xyz="${axis}"/>
      <limit lower="${lower}" upper="${upper}" effort="${effort}" velocity="${velocity}"/>
      <dynamics damping="${damping}" friction="${friction}"/>
    </joint>
  </xacro:macro>
</robot>

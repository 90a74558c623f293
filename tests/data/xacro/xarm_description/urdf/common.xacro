<?xml version="1.0"?>
<!-- Joint properties shared by the xarm joints. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="effort" value="50"/>      <!-- N*m -->
  <xacro:property name="velocity" value="2.0"/>   <!-- rad/s -->
  <xacro:property name="damping" value="0.1"/>    <!-- N*m*s/rad -->
  <xacro:property name="friction" value="${damping / 4}"/>  <!-- N*m -->
</robot>

<?xml version="1.0"?>
<!-- Test robot: planar 2-DoF arm (paper 5.3.1 figures: l = 1 m, m = 100 kg, I = 8.3 kg m^2)
     on a 500 kg base, shoulder 0.5 m from the base CoM, one wheel about the plane normal. -->
<robot name="planar2dof">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="500"/>
      <inertia ixx="80" ixy="0" ixz="0" iyy="90" iyz="0" izz="100"/></inertial>
  </link>
  <joint name="rw_z" type="continuous">
    <parent link="base"/><child link="wheel"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="wheel">
    <inertial><origin xyz="0 0 0"/><mass value="10"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.11"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="l1"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" velocity="1" effort="10"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.5 0 0"/><mass value="100"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="8.3" iyz="0" izz="8.3"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" velocity="1" effort="10"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.5 0 0"/><mass value="100"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="8.3" iyz="0" izz="8.3"/></inertial>
  </link>
</robot>

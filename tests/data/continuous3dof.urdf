<?xml version="1.0"?>
<!-- Test robot: spatial 3-DoF arm of continuous joints on unaligned axes, a prismatic-free
     tree with a fixed link in between, and three wheels NOT named rw_* (mapped explicitly). -->
<robot name="continuous3dof">
  <link name="bus">
    <inertial><origin xyz="0.05 -0.02 0.1" rpy="0.1 0.2 0.3"/><mass value="300"/>
      <inertia ixx="40" ixy="1" ixz="-2" iyy="50" iyz="0.5" izz="60"/></inertial>
  </link>
  <joint name="wheel_a" type="continuous">
    <parent link="bus"/><child link="wa"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
  </joint>
  <link name="wa"><inertial><origin xyz="0 0 0"/><mass value="5"/>
    <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/></inertial></link>
  <joint name="wheel_b" type="continuous">
    <parent link="bus"/><child link="wb"/><origin xyz="0 0.2 0"/><axis xyz="0 1 0"/>
  </joint>
  <link name="wb"><inertial><origin xyz="0 0 0"/><mass value="5"/>
    <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.03"/></inertial></link>
  <joint name="wheel_c" type="continuous">
    <parent link="bus"/><child link="wc"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
  </joint>
  <link name="wc"><inertial><origin xyz="0 0 0"/><mass value="5"/>
    <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.05"/></inertial></link>
  <joint name="a1" type="continuous">
    <parent link="bus"/><child link="c1"/><origin xyz="0.4 0.1 0.6" rpy="0.3 0 0.2"/><axis xyz="0 0.6 0.8"/>
  </joint>
  <link name="c1"><inertial><origin xyz="0 0 0.2" rpy="0 0.4 0"/><mass value="12"/>
    <inertia ixx="0.4" ixy="0.01" ixz="0" iyy="0.5" iyz="0" izz="0.2"/></inertial></link>
  <joint name="mount" type="fixed">
    <parent link="c1"/><child link="c1b"/><origin xyz="0 0 0.4" rpy="0 0.5 0"/>
  </joint>
  <link name="c1b"><inertial><origin xyz="0.1 0 0"/><mass value="3"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <joint name="a2" type="continuous">
    <parent link="c1b"/><child link="c2"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
  </joint>
  <link name="c2"><inertial><origin xyz="0 0.3 0"/><mass value="10"/>
    <inertia ixx="0.3" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.3"/></inertial></link>
  <joint name="a3" type="revolute">
    <parent link="c2"/><child link="c3"/><origin xyz="0 0.6 0" rpy="0 0 0.7"/><axis xyz="0.3 0 0.95"/>
    <limit lower="-3" upper="3" velocity="1" effort="10"/>
  </joint>
  <link name="c3"><inertial><origin xyz="0 0.2 0.1"/><mass value="6"/>
    <inertia ixx="0.1" ixy="0" ixz="0.01" iyy="0.03" iyz="0" izz="0.1"/></inertial></link>
</robot>

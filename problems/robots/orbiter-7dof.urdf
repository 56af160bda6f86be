<?xml version="1.0"?>
<!--
  orbiter-7dof: a free-floating servicing satellite with a cylindrical bus, NO reaction
  wheels, and a 7-DoF arm in the style of a commercial roll-pitch arm (Kinova Gen3-like
  naming and joint sequence, this project's own numbers, about 2 x its size).

  This robot exists to keep the toolkit honest about generality: nothing here follows
  ets7-7dof's conventions. Joint names Actuator1..7, link names *_Link, the end effector a
  fixed frame EndEffector_Link; joints 1, 3, 5 and 7 are `continuous` (no position limit,
  Pinocchio stores them as cos/sin); the base is a cylinder, not a box; the arm is mounted
  on the bus's curved side with joint 1's axis horizontal (radially outward), not on a top
  face; there are no wheels (RW mode does not apply); the URDF carries no acceleration
  attribute (the problems give one in [limits]). All numbers below are our design.

  Units: SI (m, kg, kg m^2, rad).
  * Bus: cylinder 1.6 m diameter x 2.0 m along base z, 1100 kg, inertia of a solid
    cylinder (m (3R^2 + L^2) / 12 = 543, m R^2 / 2 = 352 kg m^2) with small products of
    inertia, and its centre of mass 3-5 cm off the geometric centre (the base_link origin).
  * Mount: joint 1 on the bus side at [0.8, 0, 0.5] m, axis +x (rpy 0 90 0 deg).
  * Chain (every link frame has z along the arm at q = 0): roll - pitch - roll - pitch
    (elbow) - roll - pitch - roll. Segment lengths 0.30 (shoulder), 0.40 + 0.40 (upper
    arm, split at the joint-3 roll), 0.40 (forearm), 0.20 and 0.18 (wrist), 0.16 to the
    end-effector frame; 1 cm lateral offsets between the roll and pitch joints, as
    commercial arms have. Pitch limits: joint 2 +-2.2 rad, elbow +-2.6 rad, joint 6 +-2.1 rad.
  * Masses 16, 12, 12, 10, 7, 7, 5 kg (79 kg arm); each link a uniform rod of its segment's
    length and tube radius (transverse m L^2/12 + m r^2/4, axial m r^2/2), its centre of
    mass mid-segment.
  * Limits: 1.0 rad/s and 40 N m per joint (a 2 m, 79 kg arm in weightlessness needs at
    most a few N m on the named problems; see the problems' records).
  * Collision geometry (URDF primitives, each <visual> repeats its <collision>): per link
    a housing of its proximal joint (cylinder along the joint axis) and a tube along the
    segment; a 0.10 x 0.08 x 0.06 m tool box at the end of the bracelet.
-->
<robot name="orbiter-7dof">
  <link name="base_link">
    <inertial>
      <origin xyz="0.03 -0.02 -0.05" rpy="0 0 0"/>
      <mass value="1100.0"/>
      <inertia ixx="543.0" ixy="6.2" ixz="-9.5" iyy="531.0" iyz="3.1" izz="352.0"/>
    </inertial>
    <visual><geometry><cylinder radius="0.8" length="2.0"/></geometry></visual>
    <collision><geometry><cylinder radius="0.8" length="2.0"/></geometry></collision>
  </link>
  <joint name="Actuator1" type="continuous">
    <parent link="base_link"/><child link="Shoulder_Link"/>
    <origin xyz="0.8 0 0.5" rpy="0 1.5707963 0"/><axis xyz="0 0 1"/>
    <limit velocity="1.0" effort="40"/>
  </joint>
  <link name="Shoulder_Link">
    <inertial><origin xyz="0 0 0.15" rpy="0 0 0"/><mass value="16.0"/>
      <inertia ixx="0.1344" ixy="0" ixz="0" iyy="0.1344" iyz="0" izz="0.0288"/></inertial>
    <visual><origin xyz="0 0 0.075" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.15"/></geometry></visual>
    <collision><origin xyz="0 0 0.075" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.15"/></geometry></collision>
    <visual><origin xyz="0 0 0.15" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></visual>
    <collision><origin xyz="0 0 0.15" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></collision>
  </link>
  <joint name="Actuator2" type="revolute">
    <parent link="Shoulder_Link"/><child link="HalfArm1_Link"/>
    <origin xyz="0 0 0.30" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.2" upper="2.2" velocity="1.0" effort="40"/>
  </joint>
  <link name="HalfArm1_Link">
    <inertial><origin xyz="0 0 0.2" rpy="0 0 0"/><mass value="12.0"/>
      <inertia ixx="0.1691" ixy="0" ixz="0" iyy="0.1691" iyz="0" izz="0.01815"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.08" length="0.16"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.08" length="0.16"/></geometry></collision>
    <visual><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.4"/></geometry></visual>
    <collision><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.4"/></geometry></collision>
  </link>
  <joint name="Actuator3" type="continuous">
    <parent link="HalfArm1_Link"/><child link="HalfArm2_Link"/>
    <origin xyz="0 0.01 0.40" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit velocity="1.0" effort="40"/>
  </joint>
  <link name="HalfArm2_Link">
    <inertial><origin xyz="0 0 0.2" rpy="0 0 0"/><mass value="12.0"/>
      <inertia ixx="0.1691" ixy="0" ixz="0" iyy="0.1691" iyz="0" izz="0.01815"/></inertial>
    <visual><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.12"/></geometry></visual>
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.12"/></geometry></collision>
    <visual><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.4"/></geometry></visual>
    <collision><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.4"/></geometry></collision>
  </link>
  <joint name="Actuator4" type="revolute">
    <parent link="HalfArm2_Link"/><child link="ForeArm_Link"/>
    <origin xyz="0 -0.01 0.40" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" velocity="1.0" effort="40"/>
  </joint>
  <link name="ForeArm_Link">
    <inertial><origin xyz="0 0 0.2" rpy="0 0 0"/><mass value="10.0"/>
      <inertia ixx="0.1396" ixy="0" ixz="0" iyy="0.1396" iyz="0" izz="0.0125"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.07" length="0.14"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.07" length="0.14"/></geometry></collision>
    <visual><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.4"/></geometry></visual>
    <collision><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.4"/></geometry></collision>
  </link>
  <joint name="Actuator5" type="continuous">
    <parent link="ForeArm_Link"/><child link="SphericalWrist1_Link"/>
    <origin xyz="0 0.01 0.40" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit velocity="1.0" effort="40"/>
  </joint>
  <link name="SphericalWrist1_Link">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="7.0"/>
      <inertia ixx="0.02688" ixy="0" ixz="0" iyy="0.02688" iyz="0" izz="0.007088"/></inertial>
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.1"/></geometry></collision>
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.2"/></geometry></collision>
  </link>
  <joint name="Actuator6" type="revolute">
    <parent link="SphericalWrist1_Link"/><child link="SphericalWrist2_Link"/>
    <origin xyz="0 -0.01 0.20" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.1" upper="2.1" velocity="1.0" effort="40"/>
  </joint>
  <link name="SphericalWrist2_Link">
    <inertial><origin xyz="0 0 0.09" rpy="0 0 0"/><mass value="7.0"/>
      <inertia ixx="0.02244" ixy="0" ixz="0" iyy="0.02244" iyz="0" izz="0.007088"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.06" length="0.12"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.06" length="0.12"/></geometry></collision>
    <visual><origin xyz="0 0 0.09" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.18"/></geometry></visual>
    <collision><origin xyz="0 0 0.09" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.18"/></geometry></collision>
  </link>
  <joint name="Actuator7" type="continuous">
    <parent link="SphericalWrist2_Link"/><child link="Bracelet_Link"/>
    <origin xyz="0 0.01 0.18" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit velocity="1.0" effort="40"/>
  </joint>
  <link name="Bracelet_Link">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="5.0"/>
      <inertia ixx="0.006167" ixy="0" ixz="0" iyy="0.006167" iyz="0" izz="0.004"/></inertial>
    <visual><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry></visual>
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry></collision>
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></collision>
    <visual><origin xyz="0 0 0.13" rpy="0 0 0"/><geometry><box size="0.10 0.08 0.06"/></geometry></visual>
    <collision><origin xyz="0 0 0.13" rpy="0 0 0"/><geometry><box size="0.10 0.08 0.06"/></geometry></collision>
  </link>
  <joint name="EndEffector" type="fixed">
    <parent link="Bracelet_Link"/><child link="EndEffector_Link"/>
    <origin xyz="0 0 0.16" rpy="0 0 0"/>
  </joint>
  <link name="EndEffector_Link"/>
</robot>

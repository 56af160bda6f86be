<?xml version="1.0" ?>
<!--
  spart-7dof: SPART's free-floating 7-DoF manipulator, unchanged but for this comment.

  Source: https://github.com/Matteodambr/SPART, file
    URDF_models/floating_7dof_manipulator.urdf at commit
    dce0b3b1bb7c9f4b3c8c5b1089f9e1907d0694c2 (2026-04-22).
  Licence: GNU Lesser General Public License, version 3 (SPART's LICENSE.md, copied to
    problems/robots/licenses/SPART-LGPL-3.0.md). Authors: see SPART's AUTHORS.md
    (maintainer Matteo D'Ambrosio; SPART contributors Jerry V. Drew II, Andrew Bradstreet
    and others).

  What a user of this project should know about the file (planner info spart-7dof):
  * seven continuous revolute joints, no reaction wheels, a 1579.2 kg box base;
  * every joint's velocity and effort are 1e9 placeholders and no acceleration is given:
    the validity check reports rate, acceleration and torque as not checked unless a
    problem's [limits] table sets them;
  * collision geometry: boxes and cylinders.
-->

<robot name="Chaser_Robot">

  <!-- Colors -->
  <material name="Grey">
    <color rgba="0.2 0.2 0.2 1.0"/>
  </material>
  <material name="Orange">
    <color rgba="1.0 0.423529411765 0.0392156862745 1.0"/>
  </material>
  <material name="Blue">
  <color rgba="0.5 0.7 1.0 1.0"/>      
  </material>
  <material name="Red">
    <color rgba="1 0 0 1.0"/>      
  </material>



  <!--Spacecraft-->
  <link name="Chaser_Base">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <mass value="1579.20"/>
      <inertia ixx="699.98" ixy="0" ixz="0" iyy="1621.45" iyz="0" izz="1621.45"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <box size="3.1083 1.6308 1.6308"/>
      </geometry>
      <material name="Grey"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <box size="3.1083 1.6308 1.6308"/>
      </geometry>
    </collision>
  </link>

  <!-- Joint 1 -->
  <joint name="Joint_1" type="continuous">
    <parent link="Chaser_Base"/>
    <child link="Link_1"/>
    <origin rpy="3.1416 -1.570796 0" xyz="1.5 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e9" velocity="1e9"/>
  </joint>
  

  <!--Manipulator-->
  <!-- Link 1 -->
  <link name="Link_1">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0.042 0.128"/>
      <mass value="10"/>
      <inertia ixx="0.0645" ixy="0" ixz="0" iyy="0.0645" iyz="0" izz="0.0198"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.128"/>
      <geometry>
        <cylinder radius="0.063" length="0.256"/>
      </geometry>
      <material name="Blue"/>
    </visual>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.07" length="0.005"/>
      </geometry>
      <material name="Orange"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.128"/>
      <geometry>
        <cylinder radius="0.063" length="0.256"/>
      </geometry>
    </collision>
  </link>

  <!-- Joint 2 -->
  <joint name="Joint_2" type="continuous">
    <parent link="Link_1"/>
    <child link="Link_2"/>
    <origin rpy="-1.570796 0 0" xyz="0 0.084 0.256"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e9" velocity="1e9"/>
  </joint>

  <!-- Link 2 -->
  <link name="Link_2">
    <inertial>
      <origin rpy="0 0 0" xyz="0 -0.887 0.042"/>
      <mass value="17"/>
      <inertia ixx="4.4752" ixy="0" ixz="0" iyy="0.0337" iyz="0" izz="4.4752"/>
    </inertial>
    <visual>
      <origin rpy="1.570796 0 0" xyz="0 -0.887 0.084"/>
      <geometry>
        <cylinder radius="0.063" length="1.774"/>
      </geometry>
      <material name="Blue"/>
    </visual>
    <collision>
      <origin rpy="1.570796 0 0" xyz="0 -0.887 0.084"/>
      <geometry>
        <cylinder radius="0.063" length="1.774"/>
      </geometry>
    </collision>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.07" length="0.005"/>
      </geometry>
      <material name="Orange"/>
    </visual>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.063" length="0.336"/>
      </geometry>
      <material name="Blue"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.063" length="0.336"/>
      </geometry>
    </collision>
  </link>

  <!-- Joint 3 -->
  <joint name="Joint_3" type="continuous">
    <parent link="Link_2"/>
    <child link="Link_3"/>
    <origin rpy="1.5708 3.1416 0" xyz="0 -1.774 0.084"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e9" velocity="1e9"/>
  </joint>

  <!-- Link 3 -->
  <link name="Link_3">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0.042 0.063"/>
      <mass value="10"/>
      <inertia ixx="0.0232" ixy="0" ixz="0" iyy="0.0232" iyz="0" izz="0.0198"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.063"/>
      <geometry>
        <cylinder radius="0.063" length="0.126"/>
      </geometry>
      <material name="Blue"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.063"/>
      <geometry>
        <cylinder radius="0.063" length="0.126"/>
      </geometry>
    </collision>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.07" length="0.005"/>
      </geometry>
      <material name="Orange"/>
    </visual>
  </link>

  <!-- Joint 4 -->
  <joint name="Joint_4" type="continuous">
    <parent link="Link_3"/>
    <child link="Link_4"/>
    <origin rpy="-1.5708 0 0" xyz="0 0.084 0.126"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e9" velocity="1e9"/>
  </joint>

    <!-- Link 4 -->
  <link name="Link_4">
    <inertial>
      <origin rpy="0 0 0" xyz="0 -0.802 0.042"/>
      <mass value="16"/>
      <inertia ixx="3.4463" ixy="0" ixz="0" iyy="0.0318" iyz="0" izz="3.4463"/>
    </inertial>
    <visual>
      <origin rpy="1.5708 0 0" xyz="0 -0.802 0.084"/>
      <geometry>
        <cylinder radius="0.063" length="1.604"/>
      </geometry>
      <material name="Blue"/>
    </visual>
    <collision>
      <origin rpy="1.5708 0 0" xyz="0 -0.802 0.084"/>
      <geometry>
        <cylinder radius="0.063" length="1.604"/>
      </geometry>
    </collision>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.07" length="0.005"/>
      </geometry>
      <material name="Orange"/>
    </visual>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.063" length="0.336"/>
      </geometry>
      <material name="Blue"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.063" length="0.336"/>
      </geometry>
    </collision>
  </link>

  <!-- Joint 5 -->
  <joint name="Joint_5" type="continuous">
    <parent link="Link_4"/>
    <child link="Link_5"/>
    <origin rpy="1.5708 3.1416 0" xyz="0 -1.604 0.084"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e9" velocity="1e9"/>
  </joint>

    <!-- Link 5 -->
  <link name="Link_5">
    <inertial>
      <origin rpy="0 0 0" xyz="0 -0.042 0.063"/>
      <mass value="10"/>
      <inertia ixx="0.0232" ixy="0" ixz="0" iyy="0.0232" iyz="0" izz="0.0198"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.063"/>
      <geometry>
        <cylinder radius="0.063" length="0.126"/>
      </geometry>
      <material name="Blue"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.063"/>
      <geometry>
        <cylinder radius="0.063" length="0.126"/>
      </geometry>
    </collision>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.07" length="0.005"/>
      </geometry>
      <material name="Orange"/>
    </visual>
  </link>

  <!-- Joint 6 -->
  <joint name="Joint_6" type="continuous">
    <parent link="Link_5"/>
    <child link="Link_6"/>
    <origin rpy="1.5708 0 0" xyz="0 -0.084 0.126"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e9" velocity="1e9"/>
  </joint>

    <!-- Link 6 -->
  <link name="Link_6">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0.063 0.042"/>
      <mass value="10"/>
      <inertia ixx="0.0232" ixy="0" ixz="0" iyy="0.0198" iyz="0" izz="0.0232"/>
    </inertial>
    <visual>
      <origin rpy="-1.5708 0 0" xyz="0 0.063 0.084"/>
      <geometry>
        <cylinder radius="0.063" length="0.126"/>
      </geometry>
      <material name="Blue"/>
    </visual>
    <collision>
      <origin rpy="-1.5708 0 0" xyz="0 0.063 0.084"/>
      <geometry>
        <cylinder radius="0.063" length="0.126"/>
      </geometry>
    </collision>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.07" length="0.005"/>
      </geometry>
      <material name="Orange"/>
    </visual>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.063" length="0.336"/>
      </geometry>
      <material name="Blue"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.063" length="0.336"/>
      </geometry>
    </collision>
  </link>

<!-- Joint 7 -->
  <joint name="Joint_7" type="continuous">
    <parent link="Link_6"/>
    <child link="Link_7"/>
    <origin rpy="-1.5708 0 0" xyz="0 0.126 0.084"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e9" velocity="1e9"/>
  </joint>
  
  <!-- Link 7 -->
  <link name="Link_7">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.24275"/>
      <mass value="7"/>
      <inertia ixx="0.0574" ixy="0" ixz="0" iyy="0.0574" iyz="0" izz="0.0139"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.147"/>
      <geometry>
        <cylinder radius="0.063" length="0.294"/>
      </geometry>
      <material name="Blue"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.147"/>
      <geometry>
        <cylinder radius="0.063" length="0.294"/>
      </geometry>
    </collision>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder radius="0.07" length="0.005"/>
      </geometry>
      <material name="Orange"/>
    </visual>
  </link>


  <!-- Joint EE -->
  <joint name="Joint_EE" type="fixed">
    <parent link="Link_7"/>
    <child link="Link_EE"/>
    <origin rpy="0 0 0" xyz="0 0 0.294"/>
    <axis xyz="0 0 1"/>
    <limit effort="1e9" velocity="1e9"/>
  </joint>

    <!-- End-Effector -->
  <link name="Link_EE">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0032" ixy="0" ixz="0" iyy="0.0032" iyz="0" izz="0.0032"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <sphere radius="0.063"/>
      </geometry>
      <material name="Red"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <sphere radius="0.063"/>
      </geometry>
    </collision>
  </link>
  
</robot>

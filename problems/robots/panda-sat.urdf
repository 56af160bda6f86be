<?xml version="1.0" ?>
<!--
  panda-sat: Franka Emika's Panda arm (7 DoF) mounted on a small satellite box.

  Source of the arm: https://github.com/Gepetto/example-robot-data, file
    robots/panda_description/urdf/panda_collision.urdf at commit
    3f0fcdfd7a069b449648ed2f603f4279484b3a71 (its upstream: franka_ros'
    franka_description, https://github.com/frankaemika/franka_ros).
  Licence of the arm's description: Apache License 2.0 (example-robot-data's
    robots/panda_description/LICENSE, copied to problems/robots/licenses/PANDA-Apache-2.0.txt);
    Copyright Franka Emika GmbH. example-robot-data itself is BSD-3-Clause.

  What this project changed (an industrial/service arm made a free-floating space robot):
  * a root link `satellite`: a 0.7 m cube of 100 kg (inertia m a^2 / 6 = 8.1667 kg m^2 about
    each axis, the CoM at its centre) with the cube as its collision box; the arm's foot
    panda_link0 is recessed into its +z face (joint `satellite_mount` at z = 0.2 m, 0.15 m
    below the face: joint 1 sits 0.183 m above it), so that link0's collision spheres and
    cylinder lie inside the box: they are removed (the base is the one box); arm and hand
    weigh 19.6 kg: a mass ratio of about 5, against ETS-VII's 10 and SPART's 19;
  * the two fingers (prismatic joints, one a mimic) left out: 30 g in all, and the planner's
    arm is revolute joints only;
  * the zero-mass <inertial> of the frames panda_link8 and panda_hand_tcp removed (a link
    without one is massless; this project refuses a zero mass as a likely error);
  * the upstream xacro banner replaced by this comment; nothing else (joint limits, inertials,
    the collision spheres and cylinders of franka_ros' collision model are as upstream).
  No acceleration limits are given upstream: the problems set Franka's published ones
  (15, 7.5, 10, 12.5, 15, 20, 20 rad/s^2) in [limits]. No reaction wheels.
-->
<robot name="panda_sat">
    <link name="satellite">
        <inertial>
            <origin rpy="0 0 0" xyz="0 0 0"/>
            <mass value="100.0"/>
            <inertia ixx="8.1667" ixy="0" ixz="0" iyy="8.1667" iyz="0" izz="8.1667"/>
        </inertial>
        <visual>
            <geometry>
                <box size="0.7 0.7 0.7"/>
            </geometry>
        </visual>
        <collision>
            <geometry>
                <box size="0.7 0.7 0.7"/>
            </geometry>
        </collision>
    </link>
    <joint name="satellite_mount" type="fixed">
        <origin rpy="0 0 0" xyz="0 0 0.2"/>
        <parent link="satellite"/>
        <child link="panda_link0"/>
    </joint>
    <link name="panda_link0">
        <visual>
            <geometry>
                <mesh filename="package://example-robot-data/robots/panda_description/meshes/visual/link0.dae" />
            </geometry>
        </visual>
        <inertial>
            <origin rpy="0 0 0" xyz="-0.041018 -0.00014 0.049974"/>
            <mass value="0.629769"/>
            <inertia ixx="0.00315" ixy="8.2904e-07" ixz="0.00015" iyy="0.00388" iyz="8.2299e-06" izz="0.004285"/>
        </inertial>
    </link>
    <link name="panda_link1">
        <visual>
            <geometry>
                <mesh filename="package://example-robot-data/robots/panda_description/meshes/visual/link1.dae" />
            </geometry>
        </visual>
        <collision>
            <origin rpy="0 0 0" xyz="0 0 -0.1915"/>
            <geometry>
                <cylinder length="0.283" radius="0.09"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 -0.05000000000000002"/>
            <geometry>
                <sphere radius="0.09"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 -0.33299999999999996"/>
            <geometry>
                <sphere radius="0.09"/>
            </geometry>
        </collision>
        <inertial>
            <origin rpy="0 0 0" xyz="0.003875 0.002081 -0.04762"/>
            <mass value="4.970684"/>
            <inertia ixx="0.70337" ixy="-0.000139" ixz="0.006772" iyy="0.70661" iyz="0.019169" izz="0.009117"/>
        </inertial>
    </link>
    <joint name="panda_joint1" type="revolute">
        <origin rpy="0 0 0" xyz="0 0 0.333"/>
        <parent link="panda_link0"/>
        <child link="panda_link1"/>
        <axis xyz="0 0 1"/>
        <limit effort="87.0" lower="-2.8973" upper="2.8973" velocity="2.175"/>
        <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-2.8973" soft_upper_limit="2.8973"/>
        <dynamics D="1" K="7000" damping="0.003" friction="0.0" mu_coulomb="0" mu_viscous="16"/>
    </joint>
    <link name="panda_link2">
        <visual>
            <geometry>
                <mesh filename="package://example-robot-data/robots/panda_description/meshes/visual/link2.dae" />
            </geometry>
        </visual>
        <collision>
            <origin rpy="0 0 0" xyz="0 0 0"/>
            <geometry>
                <cylinder length="0.12" radius="0.09"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 0.06"/>
            <geometry>
                <sphere radius="0.09"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 -0.06"/>
            <geometry>
                <sphere radius="0.09"/>
            </geometry>
        </collision>
        <inertial>
            <origin rpy="0 0 0" xyz="-0.003141 -0.02872  0.003495"/>
            <mass value="0.646926"/>
            <inertia ixx="0.007962" ixy="-0.003925" ixz="0.010254" iyy="0.02811" iyz="0.000704" izz="0.025995"/>
        </inertial>
    </link>
    <joint name="panda_joint2" type="revolute">
        <origin rpy="-1.5707963267948966 0 0" xyz="0 0 0"/>
        <parent link="panda_link1"/>
        <child link="panda_link2"/>
        <axis xyz="0 0 1"/>
        <limit effort="87.0" lower="-1.7628" upper="1.7628" velocity="2.175"/>
        <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-1.7628" soft_upper_limit="1.7628"/>
        <dynamics D="1" K="7000" damping="0.003" friction="0.0" mu_coulomb="0" mu_viscous="16"/>
    </joint>
    <link name="panda_link3">
        <visual>
            <geometry>
                <mesh filename="package://example-robot-data/robots/panda_description/meshes/visual/link3.dae" />
            </geometry>
        </visual>
        <collision>
            <origin rpy="0 0 0" xyz="0 0 -0.145"/>
            <geometry>
                <cylinder length="0.15" radius="0.09"/>
            </geometry>
            </collision>
            <collision>
            <origin xyz="0 0 -0.06999999999999999"/>
            <geometry>
                <sphere radius="0.09"/>
            </geometry>
            </collision>
            <collision>
            <origin xyz="0 0 -0.21999999999999997"/>
            <geometry>
                <sphere radius="0.09"/>
            </geometry>
            </collision>
        <inertial>
            <origin rpy="0 0 0" xyz="2.7518e-02 3.9252e-02 -6.6502e-02"/>
            <mass value="3.228604"/>
            <inertia ixx="0.037242" ixy="-0.004761" ixz="-0.011396" iyy="0.036155" iyz="-0.012805" izz="0.01083"/>
        </inertial>
    </link>
    <joint name="panda_joint3" type="revolute">
        <origin rpy="1.5707963267948966 0 0" xyz="0 -0.316 0"/>
        <parent link="panda_link2"/>
        <child link="panda_link3"/>
        <axis xyz="0 0 1"/>
        <limit effort="87.0" lower="-2.8973" upper="2.8973" velocity="2.175"/>
        <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-2.8973" soft_upper_limit="2.8973"/>
        <dynamics D="1" K="7000" damping="0.003" friction="0.0" mu_coulomb="0" mu_viscous="16"/>
    </joint>
    <link name="panda_link4">
        <visual>
            <geometry>
                <mesh filename="package://example-robot-data/robots/panda_description/meshes/visual/link4.dae"/>
            </geometry>
        </visual>
        <collision>
            <origin rpy="0 0 0" xyz="0 0 0"/>
            <geometry>
                <cylinder length="0.12" radius="0.09"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 0.06"/>
            <geometry>
                <sphere radius="0.09"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 -0.06"/>
            <geometry>
                <sphere radius="0.09"/>
            </geometry>
        </collision>
        <inertial>
            <origin rpy="0 0 0" xyz="-5.317e-02 1.04419e-01 2.7454e-02"/>
            <mass value="3.587895"/>
            <inertia ixx="0.025853" ixy="0.007796" ixz="-0.001332" iyy="0.019552" iyz="0.008641" izz="0.028323"/>
        </inertial>
    </link>
    <joint name="panda_joint4" type="revolute">
        <origin rpy="1.5707963267948966 0 0" xyz="0.0825 0 0"/>
        <parent link="panda_link3"/>
        <child link="panda_link4"/>
        <axis xyz="0 0 1"/>
        <limit effort="87.0" lower="-3.0718" upper="-0.0698" velocity="2.175"/>
        <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-3.0718" soft_upper_limit="-0.0698"/>
        <dynamics D="1" K="7000" damping="0.003" friction="0.0" mu_coulomb="0" mu_viscous="16"/>
    </joint>
    <link name="panda_link5">
        <visual>
            <geometry>
                <mesh filename="package://example-robot-data/robots/panda_description/meshes/visual/link5.dae" />
            </geometry>
        </visual>
        <collision>
            <origin rpy="0 0 0" xyz="0 0 -0.26"/>
            <geometry>
                <cylinder length="0.1" radius="0.09"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 -0.21000000000000002"/>
            <geometry>
                <sphere radius="0.09"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 -0.31"/>
            <geometry>
                <sphere radius="0.09"/>
            </geometry>
        </collision>
        <collision>
            <origin rpy="0 0 0.08" xyz="0 0.08 -0.13"/>
            <geometry>
                <cylinder length="0.14" radius="0.055"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0.08 -0.06"/>
            <geometry>
                <sphere radius="0.055"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0.08 -0.2"/>
            <geometry>
                <sphere radius="0.055"/>
            </geometry>
        </collision>
        <inertial>
            <origin rpy="0 0 0" xyz="-1.1953e-02 4.1065e-02 -3.8437e-02"/>
            <mass value="1.225946"/>
            <inertia ixx="0.035549" ixy="-0.002117" ixz="-0.004037" iyy="0.029474" iyz="0.000229" izz="0.008627"/>
        </inertial>
    </link>
    <joint name="panda_joint5" type="revolute">
        <origin rpy="-1.5707963267948966 0 0" xyz="-0.0825 0.384 0"/>
        <parent link="panda_link4"/>
        <child link="panda_link5"/>
        <axis xyz="0 0 1"/>
        <limit effort="12.0" lower="-2.8973" upper="2.8973" velocity="2.61"/>
        <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-2.8973" soft_upper_limit="2.8973"/>
        <dynamics D="1" K="7000" damping="0.003" friction="0.0" mu_coulomb="0" mu_viscous="16"/>
    </joint>
    <link name="panda_link6">
        <visual>
            <geometry>
                <mesh filename="package://example-robot-data/robots/panda_description/meshes/visual/link6.dae" />
            </geometry>
        </visual>
        <collision>
            <origin rpy="0 0 0" xyz="0 0 -0.03"/>
            <geometry>
                <cylinder length="0.08" radius="0.08"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 0.010000000000000002"/>
            <geometry>
                <sphere radius="0.08"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 -0.07"/>
            <geometry>
                <sphere radius="0.08"/>
            </geometry>
        </collision>
        <inertial>
            <origin rpy="0 0 0" xyz="6.0149e-02 -1.4117e-02 -1.0517e-02"/>
            <mass value="1.666555"/>
            <inertia ixx="0.001964" ixy="0.000109" ixz="-0.001158" iyy="0.004354" iyz="0.000341" izz="0.005433"/>
        </inertial>
    </link>
    <joint name="panda_joint6" type="revolute">
        <origin rpy="1.5707963267948966 0 0" xyz="0 0 0"/>
        <parent link="panda_link5"/>
        <child link="panda_link6"/>
        <axis xyz="0 0 1"/>
        <limit effort="12.0" lower="-0.0175" upper="3.7525" velocity="2.61"/>
        <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-0.0175" soft_upper_limit="3.7525"/>
        <dynamics D="1" K="7000" damping="0.003" friction="0.0" mu_coulomb="0" mu_viscous="16"/>
    </joint>
    <link name="panda_link7">
        <visual>
            <geometry>
                <mesh filename="package://example-robot-data/robots/panda_description/meshes/visual/link7.dae" />
            </geometry>
        </visual>
        <collision>
            <origin rpy="0 0 0" xyz="0 0 0.01"/>
            <geometry>
                <cylinder length="0.14" radius="0.07"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 0.08"/>
            <geometry>
                <sphere radius="0.07"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0 -0.060000000000000005"/>
            <geometry>
                <sphere radius="0.07"/>
            </geometry>
        </collision>
        <collision>
            <origin rpy="1.57 0 -0.785" xyz="0.04 0.04 0.09"/>
            <geometry>
                <cylinder length="0.01" radius="0.045"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0.043535534 0.043535534 0.09"/>
            <geometry>
                <sphere radius="0.045"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0.036464466 0.036464466 0.09"/>
            <geometry>
                <sphere radius="0.045"/>
        </geometry>
        </collision>
        <inertial>
            <origin rpy="0 0 0" xyz="1.0517e-02 -4.252e-03 6.1597e-02"/>
            <mass value="0.735522"/>
            <inertia ixx="0.012516" ixy="-0.000428" ixz="-0.001196" iyy="0.010027" iyz="-0.000741" izz="0.004815"/>
        </inertial>
    </link>
    <joint name="panda_joint7" type="revolute">
        <origin rpy="1.5707963267948966 0 0" xyz="0.088 0 0"/>
        <parent link="panda_link6"/>
        <child link="panda_link7"/>
        <axis xyz="0 0 1"/>
        <limit effort="12.0" lower="-2.8973" upper="2.8973" velocity="2.61"/>
        <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-2.8973" soft_upper_limit="2.8973"/>
        <dynamics D="1" K="7000" damping="0.003" friction="0.0" mu_coulomb="0" mu_viscous="16"/>
    </joint>
    <link name="panda_link8"></link>
    <joint name="panda_joint8" type="fixed">
        <origin rpy="0 0 0" xyz="0 0 0.107"/>
        <parent link="panda_link7"/>
        <child link="panda_link8"/>
    </joint>
    <joint name="panda_hand_joint" type="fixed">
        <parent link="panda_link8"/>
        <child link="panda_hand"/>
        <origin rpy="0 0 -0.7853981633974483" xyz="0 0 0"/>
    </joint>
    <link name="panda_hand">
        <visual>
            <geometry>
                <mesh filename="package://example-robot-data/robots/panda_description/meshes/visual/hand.dae" />
            </geometry>
        </visual>
        <collision>
            <origin rpy="1.57 0 0" xyz="0 0 3e-2"/>
            <geometry>
                <cylinder length="0.15" radius="0.05"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 -0.075 3e-2"/>
            <geometry>
                <sphere radius="0.05"/>
            </geometry>
        </collision>
        <collision>
            <origin xyz="0 0.075 3e-2"/>
            <geometry>
                <sphere radius="0.05"/>
            </geometry>
        </collision>
        <inertial>
            <origin rpy="0 0 0" xyz="-0.01 0 0.03"/>
            <mass value="0.73"/>
            <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0017"/>
        </inertial>
    </link>
    <!-- Define the hand_tcp frame -->
    <link name="panda_hand_tcp"></link>
    <joint name="panda_hand_tcp_joint" type="fixed">
        <origin rpy="0 0 0" xyz="0 0 0.1034"/>
        <parent link="panda_hand"/>
        <child link="panda_hand_tcp"/>
    </joint>
</robot>

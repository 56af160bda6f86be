<?xml version="1.0"?>
<!--
  ets7-7dof: ETS-VII-like free-floating chaser satellite with a redundant
  7-DoF arm and three reaction wheels (Sone & Nenchev, sections 2.1, 4, 5).

  Units: SI (m, kg, kg m^2, rad). The root link `base_link` has its origin at
  the base centre of mass; the planner attaches a free-flyer joint to it.

  WHERE THE NUMBERS COME FROM
  * Base: mass 2552 kg and inertia about the base CoM
      [[6206, 48.16, 78.52], [48.16, 3541, -29.22], [78.52, -29.22, 7087]] kg m^2
    and the arm mount (joint 1) at [-0.785, -0.295, 1.0] m from the base CoM:
    the public ETS-VII model of the bMSd toolbox. The drawing/collision box is
    2.5 x 2.5 x 2.0 m centred on the CoM, so the mount lies on its top face
    (z = +1.0 m).
  * Links 1..7: masses and principal inertias of the paper's Table 1, given
    literally (ixx, iyy, izz of Table 1) in the frame named by each inertial
    `rpy`, which turns the link's long principal axis along the link.
  * Wheels rw_x, rw_y, rw_z: 10 kg, spin inertia 0.11 kg m^2 (paper 2.1), on
    the base x, y, z axes; transverse inertia 0.06 kg m^2 (a 0.15 m disk).
    Their masses add to the base (total system mass 2552 + 30 + 210 kg).

  GEOMETRY (paper Fig. 1 is not available; this is our design)
  Kinematic type: yaw - pitch - roll - pitch(elbow) - roll - pitch - roll, the
  arm pointing straight up (+z) at theta = 0, wrist straight at theta6 = 0.
  * Table 1 fixes link sizes: a slender rod with I = m L^2 / 12 gives
    link 3 about 1.0 m along its z (upper arm), link 4 about 0.81 m along its
    x (forearm), link 5 about 0.36 m along z (forearm roll), link 7 about
    0.24 m along z (tool roll); links 1, 2 and 6 are compact.
  * Joint 1 (shoulder yaw) axis is -z (into the base) and its frame is yawed
    by 30.6 deg (0.534 rad); joint 2 (shoulder pitch) axis is that frame's y;
    the elbow axis is -y. These sign choices are what make both paper
    configurations sensible at once: the stowed [pi/2, -pi/2, 0, -pi, pi, *, *]
    lays the folded arm flat along the base top (0.325 m above it, the elbow
    0.04 m past the -x face), and the PTP final configuration
    [-120 50 0 -60 180 180 0] deg reaches out beyond the -x face.
  * Offsets: shoulder 0.325 m up and 0.375 m sideways along the pitch axis
    (ETS-VII: J1-J2 [0, 0.275, 0.35] m); J2-J3 0.19 m and J3-J4 0.83 m along
    the upper arm (upper arm 1.02 m); elbow offset 0.36 m along the elbow
    axis, so the forearm folds fully (theta4 = +-pi) beside the upper arm;
    J4-J5 0.59 m and J5-J6 0.20 m along the forearm (0.79 m to the wrist
    centre); wrist offset 0.12 m along the wrist-pitch axis so the hand folds
    back (theta6 = pi, used in every paper configuration) beside the forearm;
    J6-J7 0.18 m and the camera 0.25 m beyond J7 on the tool axis. Link CoMs
    sit at the middle of each segment.
  * How the numbers were chosen: a search over the offsets, lengths (within
    about 25 % of the rod lengths above) and axis signs, scoring the paper's
    reactionless paths on the 1-D reaction null space of the positioning
    subchain (dq/dtheta4 = n / n_4, eqs. 5, 10): from q_i and from q_f to the
    fold theta4 = -pi (3-phase FA-1, FA-2), from the deploy-partial final
    configuration to the fold, and the unfolding from the stowed
    configuration; then, among the candidates, the 3-phase roll deviation
    against JS-C, IJ-C and TJ-C (paper Fig. 9). On this geometry every path
    stays away from algorithmic singularities (smallest singular value of
    M~_wm,P >= 1.3 kg m^2, |n| / |n_4| <= 3.8) and keeps the arm's joint
    axes at least 0.12 m above the base top. The price: the camera of the PTP
    final configuration lands at [-1.71, 0.35, 1.86] m, 0.19 m from the
    paper's task-space target [-1.7, 0.45, 1.7] m (mostly in height).
  * Joint 2 is limited to [-pi/2, pi/2] (the paper restricts theta2 so the
    arm cannot pass through the base); joint 4 to [-1.75 pi, 1.05 pi] so that
    both the folded +-pi and the -300 deg of deploy-partial are reachable.
  * Frames: `wrist` = wrist centre (joint 5 and joint 6 axes meet there),
    used by eq. (7); `camera` = hand camera, the end effector.
  Rates: 0.1 rad/s on every arm joint (slow space-arm rates); effort 100 N m.
-->
<robot name="ets7-7dof">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2552.0"/>
      <inertia ixx="6206.0" ixy="48.16" ixz="78.52" iyy="3541.0" iyz="-29.22" izz="7087.0"/>
    </inertial>
    <visual><geometry><box size="2.5 2.5 2.0"/></geometry></visual>
    <collision><geometry><box size="2.5 2.5 2.0"/></geometry></collision>
  </link>

  <!-- reaction wheels: continuous joints on the base axes -->
  <joint name="rw_x" type="continuous">
    <parent link="base_link"/><child link="rw_x_link"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  </joint>
  <link name="rw_x_link">
    <inertial><origin xyz="0 0 0"/><mass value="10.0"/>
      <inertia ixx="0.11" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.06"/></inertial>
  </link>
  <joint name="rw_y" type="continuous">
    <parent link="base_link"/><child link="rw_y_link"/>
    <origin xyz="0 0.4 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
  </joint>
  <link name="rw_y_link">
    <inertial><origin xyz="0 0 0"/><mass value="10.0"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.11" iyz="0" izz="0.06"/></inertial>
  </link>
  <joint name="rw_z" type="continuous">
    <parent link="base_link"/><child link="rw_z_link"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="rw_z_link">
    <inertial><origin xyz="0 0 0"/><mass value="10.0"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.11"/></inertial>
  </link>

  <!-- arm -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="-0.785 -0.295 1.0" rpy="0 0 0.534"/><axis xyz="0 0 -1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="0.1" effort="100"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0 0.1875 0.1625" rpy="0 0 0"/><mass value="30.0"/>
      <inertia ixx="0.0671" ixy="0" ixz="0" iyy="0.0671" iyz="0" izz="0.0851"/></inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0.375 0.325" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5707964" upper="1.5707964" velocity="0.1" effort="100"/>
  </joint>
  <link name="link2">
    <!-- Table 1 x axis (0.0843) along the upper arm -->
    <inertial><origin xyz="0 0 0.095" rpy="0 -1.5707963 0"/><mass value="30.0"/>
      <inertia ixx="0.0843" ixy="0" ixz="0" iyy="0.267" iyz="0" izz="0.267"/></inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="0.1" effort="100"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0 0 0.415" rpy="0 0 0"/><mass value="45.0"/>
      <inertia ixx="3.81" ixy="0" ixz="0" iyy="3.81" iyz="0" izz="0.127"/></inertial>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0 -0.36 0.83" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-5.4977871" upper="3.2986723" velocity="0.1" effort="100"/>
  </joint>
  <link name="link4">
    <!-- Table 1 x axis (0.113) along the forearm -->
    <inertial><origin xyz="0 0 0.295" rpy="0 -1.5707963 0"/><mass value="40.0"/>
      <inertia ixx="0.113" ixy="0" ixz="0" iyy="2.19" iyz="0" izz="2.19"/></inertial>
  </link>

  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.59" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="0.1" effort="100"/>
  </joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="20.0"/>
      <inertia ixx="0.213" ixy="0" ixz="0" iyy="0.213" iyz="0" izz="0.0250"/></inertial>
  </link>

  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" velocity="0.1" effort="100"/>
  </joint>
  <link name="link6">
    <!-- Table 1 x axis (0.0250) along the wrist offset (y) -->
    <inertial><origin xyz="0 0.06 0.09" rpy="0 0 1.5707963"/><mass value="20.0"/>
      <inertia ixx="0.0250" ixy="0" ixz="0" iyy="0.0292" iyz="0" izz="0.0292"/></inertial>
  </link>

  <joint name="joint7" type="revolute">
    <parent link="link6"/><child link="link7"/>
    <origin xyz="0 0.12 0.18" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="0.1" effort="100"/>
  </joint>
  <link name="link7">
    <inertial><origin xyz="0 0 0.125" rpy="0 0 0"/><mass value="25.0"/>
      <inertia ixx="0.0990" ixy="0" ixz="0" iyy="0.0990" iyz="0" izz="0.0313"/></inertial>
  </link>

  <!-- frames -->
  <joint name="wrist_fixed" type="fixed">
    <parent link="link5"/><child link="wrist"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
  <link name="wrist"/>
  <joint name="camera_fixed" type="fixed">
    <parent link="link7"/><child link="camera"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
  <link name="camera"/>
</robot>

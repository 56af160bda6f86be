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
  LIMITS (one source for every planner and the validity check; a problem's
  [limits] table may only tighten them)
  * Arm joints: 1.0 rad/s, 1.5 rad/s^2 (the `acceleration` attribute on
    <limit> is this project's extension; urdfdom ignores it), 100 N m. Why:
    the paper's maneuvers fold and unfold the elbow in 5 s reactionless
    phases; rns-3phase needs 0.79 rad/s and 0.67 rad/s^2 there, so a slower
    arm could not fly the paper's own plans. 1.5 rad/s^2 is the acceleration
    the NLP prototypes were held to. Torques by inverse dynamics of the
    free-floating arm: at most 54 N m over every plan of the named problems
    (nlp-3phase, at the rate limit), 15 N m for rns-3phase; 100 N m keeps a
    margin of about 2 over the largest.
  * Wheels: 0.2 N m and 628.3 rad/s (6000 rpm): the class of a 50-100 N m s
    momentum wheel such as Honeywell's HR16 (6000 rpm, 0.1-0.2 N m maximum
    torque, data sheet); 0.11 kg m^2 at 6000 rpm stores 69 N m s.

  COLLISION GEOMETRY (URDF primitives only; every <visual> repeats its
  <collision>; inertials are unchanged)
  Each link covers the segment from its joint origin to the next joint origin
  and carries the housing of its own (proximal) joint. Cylinders lie along the
  link's z axis unless marked "along Jk axis" (rpy 90 deg about x). Sizes are
  diameters x lengths in m.
  * link1: yaw column 0.16 x 0.325 from J1 (base top) up to the J2 height,
    corner sphere 0.16, shoulder bracket 0.13 x 0.295 along the J2 axis from
    the column to J2. It is mounted on the base, so it is not checked against
    the base box.
  * link2: J2 pitch housing 0.18 x 0.18 along J2 axis, centred on J2; tube
    0.15 x 0.19 from J2 to J3.
  * link3: J3 roll housing 0.17 x 0.12 above J3; upper-arm tube 0.13 x 0.83;
    elbow corner sphere 0.13; elbow-offset tube 0.13 x 0.36 along J4 axis at
    the elbow end (z = 0.83) out to J4. The offset sits at the elbow end, so
    with the elbow folded (theta4 = +-pi) the forearm lies 0.36 m axis to axis
    beside the upper-arm tube (0.226 m clearance between surfaces).
  * link4: J4 elbow housing 0.16 x 0.16 along J4 axis, centred on J4; forearm
    tube 0.09 x 0.59 from J4 to J5.
  * link5: J5 roll housing 0.10 x 0.10 from J5 toward the wrist; forearm tube
    0.09 x 0.20 from J5 to J6 (wrist centre).
  * link6: J6 wrist-pitch housing 0.13 x 0.13 along J6 axis, centred on the
    wrist centre; wrist-offset tube 0.09 x 0.12 along J6 axis, knuckle sphere
    0.09, tube 0.09 x 0.18 at y = 0.12 out to J7. The offset sits at the
    wrist-centre end, so with the hand folded back (theta6 = pi) the hand runs
    0.12 m axis to axis beside the last 0.43 m of the forearm.
  * link7: J7 roll housing 0.09 x 0.08; tool tube 0.08 x 0.15 from J7 to the
    camera body.
  * camera (merged into the joint-7 body): box 0.10 (x) x 0.08 (y, the
    wrist-offset direction) x 0.10 (z) just behind the camera frame, so its
    front face lies on that frame.
  Why these sizes: the 0.12 m wrist offset is what limits them. When the hand
  is folded back (every paper configuration), the radius of the forearm plus
  the radius of the hand must be <= 0.10 m to keep 0.02 m between them. The
  forearm and wrist are 0.09 m tubes (0.10 m roll housing) and the hand is a
  0.08 m tube (0.09 m roll housing). That leaves 0.025 m between the J5 and J7
  housings, 0.030 m from the forearm tube to the J7 housing and to the camera
  box, and 0.036 m from the forearm end to the J6-J7 tube. These sizes are at
  the low end of ETS-VII-class tubes. The shoulder and upper arm, which have
  room to spare, are 0.13 to 0.18 m. The camera box's narrow side faces the
  forearm only at theta7 = 0. If the hand is folded and theta7 is turned, the
  box corner comes closer: 0.020 m at 30 deg and 0.012 m at 45 deg, then
  0.025 m again at 90 deg. The stowed arm's axes lie 0.325 m above the base
  top, which leaves >= 0.235 m (J2 housing to base).
  Measured clearances (Pinocchio geometry model + coal; minimum over the
  checked pairs: arm bodies of joints 2..7 against the base box, and arm
  bodies of joints i, j with |i - j| >= 2), configurations in deg:
    stowed [90 -90 0 -180 180 180 0]          0.025  link5-link7 (J5/J7 housings)
    ptp q_i [-20 -40 0 -60 180 180 0]         0.025  link5-link7 (J5/J7 housings)
    ptp q_f [-120 50 0 -60 180 180 0]         0.025  link5-link7 (J5/J7 housings)
    q_i with theta4 = -180                    0.025  link5-link7 (J5/J7 housings)
    q_f with theta4 = -180                    0.025  link5-link7 (J5/J7 housings)
    inspection q0 [90 -30 0 -70 180 -30 0]    0.125  link1-link3 (bracket/upper-arm tube)
    deploy-partial final [90 50 0 -300 0 20 0] 0.125 link1-link3 (bracket/J3 housing)
  In the folded configurations the next closest pairs are link4-link7 at
  0.030, link4-link6 at 0.036 and link1-link6 at 0.085 (0.125 link1-link3
  with the arm raised). The arm-to-base minimum is 0.235 m (J2 housing) in
  every configuration above.
  The link1-link3 value is the 0.19 m J2-J3 distance minus the 0.065 m
  bracket radius, whatever theta2 is.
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
    <limit effort="0.2" velocity="628.3"/>
  </joint>
  <link name="rw_x_link">
    <inertial><origin xyz="0 0 0"/><mass value="10.0"/>
      <inertia ixx="0.11" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.06"/></inertial>
  </link>
  <joint name="rw_y" type="continuous">
    <parent link="base_link"/><child link="rw_y_link"/>
    <origin xyz="0 0.4 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit effort="0.2" velocity="628.3"/>
  </joint>
  <link name="rw_y_link">
    <inertial><origin xyz="0 0 0"/><mass value="10.0"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.11" iyz="0" izz="0.06"/></inertial>
  </link>
  <joint name="rw_z" type="continuous">
    <parent link="base_link"/><child link="rw_z_link"/>
    <origin xyz="0 0 -0.4" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="0.2" velocity="628.3"/>
  </joint>
  <link name="rw_z_link">
    <inertial><origin xyz="0 0 0"/><mass value="10.0"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.11"/></inertial>
  </link>

  <!-- arm -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="-0.785 -0.295 1.0" rpy="0 0 0.534"/><axis xyz="0 0 -1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="1.0" effort="100" acceleration="1.5"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0 0.1875 0.1625" rpy="0 0 0"/><mass value="30.0"/>
      <inertia ixx="0.0671" ixy="0" ixz="0" iyy="0.0671" iyz="0" izz="0.0851"/></inertial>
    <!-- yaw column: J1 at the base top up to the J2 height (cylinder, 0.16 m dia x 0.325 m) -->
    <visual><origin xyz="0 0 0.1625" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="0.325"/></geometry></visual>
    <collision><origin xyz="0 0 0.1625" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="0.325"/></geometry></collision>
    <!-- shoulder bracket along the J2 axis (cylinder, 0.13 m dia x 0.295 m) -->
    <visual><origin xyz="0 0.2275 0.325" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.065" length="0.295"/></geometry></visual>
    <collision><origin xyz="0 0.2275 0.325" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.065" length="0.295"/></geometry></collision>
    <!-- column top / bracket corner (sphere, 0.16 m dia) -->
    <visual><origin xyz="0 0 0.325" rpy="0 0 0"/><geometry><sphere radius="0.08"/></geometry></visual>
    <collision><origin xyz="0 0 0.325" rpy="0 0 0"/><geometry><sphere radius="0.08"/></geometry></collision>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0.375 0.325" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5707964" upper="1.5707964" velocity="1.0" effort="100" acceleration="1.5"/>
  </joint>
  <link name="link2">
    <!-- Table 1 x axis (0.0843) along the upper arm -->
    <inertial><origin xyz="0 0 0.095" rpy="0 -1.5707963 0"/><mass value="30.0"/>
      <inertia ixx="0.0843" ixy="0" ixz="0" iyy="0.267" iyz="0" izz="0.267"/></inertial>
    <!-- J2 pitch housing, along the J2 axis (cylinder, 0.18 m dia x 0.18 m) -->
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.09" length="0.18"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.09" length="0.18"/></geometry></collision>
    <!-- J2-J3 tube (cylinder, 0.15 m dia x 0.19 m) -->
    <visual><origin xyz="0 0 0.095" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.19"/></geometry></visual>
    <collision><origin xyz="0 0 0.095" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.19"/></geometry></collision>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="1.0" effort="100" acceleration="1.5"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0 0 0.415" rpy="0 0 0"/><mass value="45.0"/>
      <inertia ixx="3.81" ixy="0" ixz="0" iyy="3.81" iyz="0" izz="0.127"/></inertial>
    <!-- J3 roll housing (cylinder, 0.17 m dia x 0.12 m) -->
    <visual><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><cylinder radius="0.085" length="0.12"/></geometry></visual>
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><cylinder radius="0.085" length="0.12"/></geometry></collision>
    <!-- upper-arm tube (cylinder, 0.13 m dia x 0.83 m) -->
    <visual><origin xyz="0 0 0.415" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.83"/></geometry></visual>
    <collision><origin xyz="0 0 0.415" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.83"/></geometry></collision>
    <!-- elbow corner (sphere, 0.13 m dia) -->
    <visual><origin xyz="0 0 0.83" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry></visual>
    <collision><origin xyz="0 0 0.83" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry></collision>
    <!-- elbow offset along the J4 axis (cylinder, 0.13 m dia x 0.36 m) -->
    <visual><origin xyz="0 -0.18 0.83" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.065" length="0.36"/></geometry></visual>
    <collision><origin xyz="0 -0.18 0.83" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.065" length="0.36"/></geometry></collision>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0 -0.36 0.83" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-5.4977871" upper="3.2986723" velocity="1.0" effort="100" acceleration="1.5"/>
  </joint>
  <link name="link4">
    <!-- Table 1 x axis (0.113) along the forearm -->
    <inertial><origin xyz="0 0 0.295" rpy="0 -1.5707963 0"/><mass value="40.0"/>
      <inertia ixx="0.113" ixy="0" ixz="0" iyy="2.19" iyz="0" izz="2.19"/></inertial>
    <!-- J4 elbow housing, along the J4 axis (cylinder, 0.16 m dia x 0.16 m) -->
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.08" length="0.16"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.08" length="0.16"/></geometry></collision>
    <!-- forearm tube J4-J5 (cylinder, 0.09 m dia x 0.59 m) -->
    <visual><origin xyz="0 0 0.295" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.59"/></geometry></visual>
    <collision><origin xyz="0 0 0.295" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.59"/></geometry></collision>
  </link>

  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.59" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="1.0" effort="100" acceleration="1.5"/>
  </joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="20.0"/>
      <inertia ixx="0.213" ixy="0" ixz="0" iyy="0.213" iyz="0" izz="0.0250"/></inertial>
    <!-- J5 roll housing (cylinder, 0.1 m dia x 0.1 m) -->
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></collision>
    <!-- forearm tube J5-J6 (cylinder, 0.09 m dia x 0.2 m) -->
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.2"/></geometry></collision>
  </link>

  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" velocity="1.0" effort="100" acceleration="1.5"/>
  </joint>
  <link name="link6">
    <!-- Table 1 x axis (0.0250) along the wrist offset (y) -->
    <inertial><origin xyz="0 0.06 0.09" rpy="0 0 1.5707963"/><mass value="20.0"/>
      <inertia ixx="0.0250" ixy="0" ixz="0" iyy="0.0292" iyz="0" izz="0.0292"/></inertial>
    <!-- J6 wrist-pitch housing, along the J6 axis (cylinder, 0.13 m dia x 0.13 m) -->
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.065" length="0.13"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.065" length="0.13"/></geometry></collision>
    <!-- wrist offset along the J6 axis (cylinder, 0.09 m dia x 0.12 m) -->
    <visual><origin xyz="0 0.06 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.045" length="0.12"/></geometry></visual>
    <collision><origin xyz="0 0.06 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.045" length="0.12"/></geometry></collision>
    <!-- wrist knuckle (sphere, 0.09 m dia) -->
    <visual><origin xyz="0 0.12 0" rpy="0 0 0"/><geometry><sphere radius="0.045"/></geometry></visual>
    <collision><origin xyz="0 0.12 0" rpy="0 0 0"/><geometry><sphere radius="0.045"/></geometry></collision>
    <!-- J6-J7 tube (cylinder, 0.09 m dia x 0.18 m) -->
    <visual><origin xyz="0 0.12 0.09" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.18"/></geometry></visual>
    <collision><origin xyz="0 0.12 0.09" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.18"/></geometry></collision>
  </link>

  <joint name="joint7" type="revolute">
    <parent link="link6"/><child link="link7"/>
    <origin xyz="0 0.12 0.18" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="1.0" effort="100" acceleration="1.5"/>
  </joint>
  <link name="link7">
    <inertial><origin xyz="0 0 0.125" rpy="0 0 0"/><mass value="25.0"/>
      <inertia ixx="0.0990" ixy="0" ixz="0" iyy="0.0990" iyz="0" izz="0.0313"/></inertial>
    <!-- J7 roll housing (cylinder, 0.09 m dia x 0.08 m) -->
    <visual><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry></visual>
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry></collision>
    <!-- tool tube J7-camera (cylinder, 0.08 m dia x 0.15 m) -->
    <visual><origin xyz="0 0 0.075" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.15"/></geometry></visual>
    <collision><origin xyz="0 0 0.075" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.15"/></geometry></collision>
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
  <link name="camera">
    <!-- camera body (box 0.1 x 0.08 x 0.1 m) -->
    <visual><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><box size="0.1 0.08 0.1"/></geometry></visual>
    <collision><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><box size="0.1 0.08 0.1"/></geometry></collision>
  </link>
</robot>

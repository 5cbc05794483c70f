<?xml version="1.0"?>
<!--
  isac_arm: the right arm of an ISAC-like upper-torso humanoid on a fixed torso (6 DOF).

  ISAC (Intelligent Soft Arm Control, Vanderbilt CIS) is the robot of the verbs-and-adverbs thesis
  (shared/seeds/verbs-and-adverbs-thesis.md, ch. II and IV). The thesis recorded its examples "relative
  to a point centred on ISAC's right shoulder" in polar coordinates (angle about the shoulder, distance
  from the body, height above the floor; Figure 10). This model reproduces that layout, not the real
  robot: ISAC's McKibben-muscle arms are not modelled and no number below was measured on ISAC.
  Every number is approximate and anthropometric (an adult of about 1.75 m), rounded for a robot.

  Layout (all frames right-handed; x forward, y to the robot's left, z up):
    torso            root link, fixed to the world (no floating base). Origin on the floor directly below
                     the torso centre. The torso is a box 0.30 deep x 0.24 wide x 1.30 high standing on
                     the floor. (A human chest is ~0.30 wide; the box is narrowed to 0.24 so that the
                     hanging upper arm, radius 0.045, clears it by 0.035 m and the forearm by 0.04 m.)
    head             fixed on top of the torso: neck cylinder and head sphere (the stereo-camera head).
    right_shoulder   fixed frame at the shoulder centre, axes aligned with the torso, at
                     (0, -0.20, 1.20) m: 1.2 m above the floor (ISAC is an upper-torso humanoid on a
                     stand, its shoulders lower than a standing adult's ~1.45 m) and 0.20 m to the right
                     (half an adult's biacromial breadth, ~0.40 m).
                     This is the origin of the thesis' polar adverb coordinates.
    right_shoulder_pitch_link, right_shoulder_roll_link
                     massless-ish (0.01 kg) intermediate links: the three shoulder axes intersect at
                     the shoulder centre (a spherical shoulder).
    right_upper_arm  shoulder -> elbow, 0.30 m along its -z axis.
    right_forearm    elbow -> wrist, 0.28 m along its -z axis.
    right_wrist_pitch_link  intermediate link of the 2-DOF wrist, origin at the wrist centre.
    right_hand       frame at the palm / grasp point, 0.10 m beyond the wrist along the hand axis.

  Posture q = 0 is the anatomical reference position: the arm hangs straight down along -z beside the
  torso, the palm faces forward (+x), every link frame is aligned with the torso frame.

  Joints (kinematic order) and sign conventions:
    right_shoulder_pitch  axis -y (torso frame). Positive = flexion: raises the arm forward (+x) and up;
                          negative = extension (the arm swings behind the body).
    right_shoulder_roll   axis +x (pitched frame). Positive = adduction, toward the body (+y);
                          NEGATIVE = ABDUCTION, the arm moves out to the robot's right (-y).
    right_shoulder_yaw    axis +z = the upper-arm axis (pointing from the elbow to the shoulder).
                          Positive = internal (medial) rotation of the humerus: with the elbow bent the
                          forearm swings toward the body; negative = external rotation.
    right_elbow           axis -y (upper-arm frame), 0.30 m below the shoulder. 0 = straight arm;
                          positive = flexion, the forearm comes forward and up.
    right_wrist_pitch     axis -y (forearm frame), at the wrist centre 0.28 m below the elbow.
                          Positive = palmar flexion (fingers toward the palm side, forward at q = 0);
                          negative = dorsal extension.
    right_wrist_yaw       axis +z = the hand's long axis (through the wrist centre; the joint origin
                          is placed on that axis at the grasp point so that the child link frame is the
                          right_hand frame). Positive turns the palm toward the body (pronation-like,
                          from the anatomical palm-forward position); negative away from it.
  The three shoulder axes intersect at the shoulder centre; the two wrist axes intersect at the
  wrist centre.

  Limits (rad; human ranges of motion, e.g. the AAOS / Kapandji normal values, reduced for a robot):
    shoulder pitch [-1.0, 3.0]   extension ~57 deg (the arm cannot go far behind), flexion ~172 deg
    shoulder roll  [-1.4, 0.35]  abduction ~80 deg, adduction ~20 deg (the body is in the way)
    shoulder yaw   [-1.5, 1.5]   external / internal rotation ~86 deg
    elbow          [0.0, 2.4]    no hyperextension, flexion ~137 deg
    wrist pitch    [-1.2, 1.2]   extension / flexion ~69 deg
    wrist yaw      [-1.5, 1.5]   ~86 deg each way (forearm pronation / supination range)
  Velocity limits (rad/s): proximal joints slower, 1.5 (shoulder pitch, roll), 2.0 (shoulder yaw,
  elbow), 3.0 (wrist). Effort limits (N m): shoulder 40 (yaw 30), elbow 25, wrist 6, roughly the
  isometric strength of an adult arm.

  Masses and inertias: segment masses from the mass fractions of Dempster / Winter ("Biomechanics and
  Motor Control of Human Movement": upper arm 0.028, forearm 0.016, hand 0.006 of body mass, ~70 kg),
  rounded: upper arm 2.0 kg, forearm 1.2 kg, hand 0.5 kg. Centres of mass at the anthropometric
  fractions of the segment length from the proximal joint (upper arm 0.436, forearm 0.430), the hand's
  at the centre of its box. Inertias are those of the collision primitive of the segment about its own
  centre (solid cylinder: I_xx = I_yy = m (3 r^2 + L^2) / 12, I_zz = m r^2 / 2; solid box:
  I_xx = m (b^2 + c^2) / 12, ...), taken about the centre of mass.
    upper arm  cylinder r 0.045, L 0.30, m 2.0: I_xx = I_yy = 0.0160125, I_zz = 0.002025
    forearm    cylinder r 0.040, L 0.28, m 1.2: I_xx = I_yy = 0.00832,   I_zz = 0.00096
    hand       box 0.04 x 0.08 x 0.14,   m 0.5: I_xx = 0.00108333, I_yy = 0.00088333, I_zz = 0.00033333
  The torso (30 kg) and head (2.5 kg) are fixed to the world; their inertias only matter to tools
  that expect every link to have one.

  Geometry: visual and collision are the same URDF primitives (no meshes). Clearances at q = 0:
  upper arm - torso 0.035 m, forearm - torso 0.040 m, hand - torso 0.040 m. Adjacent pairs
  (including forearm - hand, which meet at the wrist through the geometry-less wrist link) are
  disabled in isac_arm.srdf.
-->
<robot name="isac_arm">

  <material name="isac_grey">
    <color rgba="0.60 0.62 0.66 1.0"/>
  </material>
  <material name="isac_dark">
    <color rgba="0.25 0.27 0.30 1.0"/>
  </material>
  <material name="isac_blue">
    <color rgba="0.20 0.40 0.75 1.0"/>
  </material>
  <material name="isac_skin">
    <color rgba="0.85 0.75 0.60 1.0"/>
  </material>

  <!-- ===================== torso (root, fixed to the world) ===================== -->
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.65" rpy="0 0 0"/>
      <mass value="30.0"/>
      <!-- solid box 0.30 x 0.24 x 1.30 -->
      <inertia ixx="4.369" ixy="0" ixz="0" iyy="4.45" iyz="0" izz="0.369"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.65" rpy="0 0 0"/>
      <geometry>
        <box size="0.30 0.24 1.30"/>
      </geometry>
      <material name="isac_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.65" rpy="0 0 0"/>
      <geometry>
        <box size="0.30 0.24 1.30"/>
      </geometry>
    </collision>
  </link>

  <!-- ===================== head (fixed on the torso) ===================== -->
  <joint name="head_fixed" type="fixed">
    <parent link="torso"/>
    <child link="head"/>
    <origin xyz="0 0 1.30" rpy="0 0 0"/>
  </joint>

  <link name="head">
    <inertial>
      <origin xyz="0 0 0.19" rpy="0 0 0"/>
      <mass value="2.5"/>
      <!-- solid sphere r 0.11: 2/5 m r^2 -->
      <inertia ixx="0.0121" ixy="0" ixz="0" iyy="0.0121" iyz="0" izz="0.0121"/>
    </inertial>
    <!-- neck: cylinder r 0.05 from the torso top (z = 1.30) to z = 1.38 -->
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.05" length="0.08"/>
      </geometry>
      <material name="isac_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.05" length="0.08"/>
      </geometry>
    </collision>
    <!-- head: sphere r 0.11, centre 1.49 m above the floor -->
    <visual>
      <origin xyz="0 0 0.19" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.11"/>
      </geometry>
      <material name="isac_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.19" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.11"/>
      </geometry>
    </collision>
  </link>

  <!-- ===================== right shoulder frame (polar adverb origin) ===================== -->
  <joint name="right_shoulder_fixed" type="fixed">
    <parent link="torso"/>
    <child link="right_shoulder"/>
    <!-- 1.20 m above the floor, 0.20 m to the right of the torso centre, axes aligned with the torso -->
    <origin xyz="0 -0.20 1.20" rpy="0 0 0"/>
  </joint>

  <link name="right_shoulder">
    <!-- visual only: the shoulder joint housing (no collision: the upper arm starts inside it) -->
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.05"/>
      </geometry>
      <material name="isac_dark"/>
    </visual>
  </link>

  <!-- ===================== shoulder: pitch, roll, yaw (axes intersect at the shoulder centre) ===== -->
  <!-- flexion / extension: axis -y so that positive raises the arm forward -->
  <joint name="right_shoulder_pitch" type="revolute">
    <parent link="right_shoulder"/>
    <child link="right_shoulder_pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.0" upper="3.0" velocity="1.5" effort="40.0"/>
  </joint>

  <link name="right_shoulder_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>

  <!-- abduction / adduction: axis +x; for this RIGHT arm negative = abduction (outward, -y),
       positive = adduction (toward the body, limited to 0.35 rad) -->
  <joint name="right_shoulder_roll" type="revolute">
    <parent link="right_shoulder_pitch_link"/>
    <child link="right_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.4" upper="0.35" velocity="1.5" effort="40.0"/>
  </joint>

  <link name="right_shoulder_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>

  <!-- humeral rotation about the upper-arm axis (+z, elbow -> shoulder); positive = internal rotation -->
  <joint name="right_shoulder_yaw" type="revolute">
    <parent link="right_shoulder_roll_link"/>
    <child link="right_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" velocity="2.0" effort="30.0"/>
  </joint>

  <!-- upper arm: shoulder centre (origin) to elbow (0, 0, -0.30) -->
  <link name="right_upper_arm">
    <inertial>
      <!-- centre of mass at 0.436 of the segment length from the shoulder -->
      <origin xyz="0 0 -0.131" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0160125" ixy="0" ixz="0" iyy="0.0160125" iyz="0" izz="0.002025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.30"/>
      </geometry>
      <material name="isac_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.30"/>
      </geometry>
    </collision>
  </link>

  <!-- ===================== elbow ===================== -->
  <!-- flexion: axis -y of the upper-arm frame; 0 = straight, positive brings the forearm forward -->
  <joint name="right_elbow" type="revolute">
    <parent link="right_upper_arm"/>
    <child link="right_forearm"/>
    <origin xyz="0 0 -0.30" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="2.4" velocity="2.0" effort="25.0"/>
  </joint>

  <!-- forearm: elbow (origin) to wrist centre (0, 0, -0.28) -->
  <link name="right_forearm">
    <inertial>
      <!-- centre of mass at 0.430 of the segment length from the elbow -->
      <origin xyz="0 0 -0.120" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00832" ixy="0" ixz="0" iyy="0.00832" iyz="0" izz="0.00096"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.04" length="0.28"/>
      </geometry>
      <material name="isac_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.04" length="0.28"/>
      </geometry>
    </collision>
  </link>

  <!-- ===================== 2-DOF wrist: pitch then yaw (axes intersect at the wrist centre) ======= -->
  <!-- flexion / extension: axis -y of the forearm frame; positive = palmar flexion -->
  <joint name="right_wrist_pitch" type="revolute">
    <parent link="right_forearm"/>
    <child link="right_wrist_pitch_link"/>
    <origin xyz="0 0 -0.28" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.2" upper="1.2" velocity="3.0" effort="6.0"/>
  </joint>

  <link name="right_wrist_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>

  <!-- rotation about the hand's long axis (+z through the wrist centre). The joint origin sits on that
       axis 0.10 m beyond the wrist, so the child frame right_hand is the palm / grasp point. -->
  <joint name="right_wrist_yaw" type="revolute">
    <parent link="right_wrist_pitch_link"/>
    <child link="right_hand"/>
    <origin xyz="0 0 -0.10" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" velocity="3.0" effort="6.0"/>
  </joint>

  <!-- hand: frame at the grasp point; palm normal +x (forward at q = 0), fingers along -z.
       The box spans 0.01 m to 0.15 m beyond the wrist centre (z = +0.09 .. -0.05 in this frame). -->
  <link name="right_hand">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00108333" ixy="0" ixz="0" iyy="0.00088333" iyz="0" izz="0.00033333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry>
        <box size="0.04 0.08 0.14"/>
      </geometry>
      <material name="isac_skin"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry>
        <box size="0.04 0.08 0.14"/>
      </geometry>
    </collision>
  </link>

</robot>

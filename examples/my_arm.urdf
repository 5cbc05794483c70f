<?xml version="1.0"?>
<!--
  my_arm: a small 4-joint arm to try `kinesynth robots show examples/my_arm.urdf` and to start a URDF of
  your own from. A fixed base column, a waist yaw, a shoulder and an elbow pitch, a wrist roll and a
  flange frame. Collision geometry is primitive shapes (boxes and cylinders): kinesynth takes the convex
  hull of every collision shape, and filters out pairs that touch in the neutral posture and adjacent links.

  Frames: x forward, y left, z up; q = 0 is the arm pointing straight up. Lengths in m, masses in kg,
  limits in rad, rad/s and N m (round numbers for a desktop arm, not a real product).
-->
<robot name="my_arm">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry><box size="0.20 0.20 0.10"/></geometry>
    </collision>
  </link>

  <joint name="waist_yaw" type="revolute">
    <parent link="base"/>
    <child link="column"/>
    <origin xyz="0 0 0.10"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="2.0" effort="40"/>
  </joint>

  <link name="column">
    <inertial>
      <origin xyz="0 0 0.10"/>
      <mass value="1.5"/>
      <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.002"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.10"/>
      <geometry><cylinder radius="0.05" length="0.20"/></geometry>
    </collision>
  </link>

  <joint name="shoulder_pitch" type="revolute">
    <parent link="column"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.20"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="1.8" velocity="1.5" effort="40"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 0.15"/>
      <mass value="1.0"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.001"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.15"/>
      <geometry><box size="0.07 0.07 0.22"/></geometry>
    </collision>
  </link>

  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 0.30"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" velocity="2.0" effort="20"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0 0 0.12"/>
      <mass value="0.6"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0005"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.13"/>
      <geometry><cylinder radius="0.03" length="0.16"/></geometry>
    </collision>
  </link>

  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0 0 0.25"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" velocity="3.0" effort="5"/>
  </joint>

  <link name="hand">
    <inertial>
      <origin xyz="0 0 0.04"/>
      <mass value="0.3"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0003"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.04"/>
      <geometry><box size="0.08 0.04 0.06"/></geometry>
    </collision>
  </link>

  <joint name="flange_joint" type="fixed">
    <parent link="hand"/>
    <child link="flange"/>
    <origin xyz="0 0 0.08"/>
  </joint>
  <link name="flange"/>
</robot>

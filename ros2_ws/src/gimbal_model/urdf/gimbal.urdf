<?xml version="1.0"?>
<!--
  Two-axis camera gimbal (paper: "Control of Inertial Stabilization Systems Using Robust Inverse
  Dynamics Control and Adaptive Control", sections 3-4). This file is the one source of the
  physical parameters: gimbal_model.params.GimbalParams.from_urdf() reads it, and the Pinocchio
  truth model is built from it.

  Link frames ARE the Denavit-Hartenberg frames of Table 1 (alpha1 = -pi/2, alpha2 = +pi/2,
  a = d = 0): base_link = frame 0 (z = azimuth axis), azimuth_link = frame 1 (z = elevation axis),
  elevation_link = frame 2 (z = line of sight). The D-H product Rz(theta) Rx(alpha) is written in
  URDF form as origin Rx(alpha) followed by a rotation about Rx(-alpha) z:
    joint 1: rpy = (-pi/2, 0, 0), axis = (0, -1, 0)
    joint 2: rpy = (+pi/2, 0, 0), axis = (0,  1, 0)
  Inertias are the paper's I1, I2 (kg m^2, about the link centre of mass, in the D-H link frame);
  masses and centre-of-mass offsets (mass imbalance) are this project's estimates.
  <dynamics friction> is the Coulomb friction (N m), <dynamics damping> the viscous friction
  (N m s/rad) on the joint's relative rate.
-->
<robot name="gimbal">
  <material name="mount_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="yoke_dark"><color rgba="0.22 0.24 0.27 1"/></material>
  <material name="camera_black"><color rgba="0.08 0.08 0.09 1"/></material>
  <material name="lens_blue"><color rgba="0.15 0.35 0.75 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.02"/></geometry>
      <material name="mount_grey"/>
    </visual>
  </link>

  <joint name="azimuth" type="revolute">
    <parent link="base_link"/>
    <child link="azimuth_link"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="1.5" velocity="3.0"/>
    <dynamics damping="0.01" friction="0.04"/>
  </joint>

  <link name="azimuth_link">
    <!-- In this frame y is down the azimuth axis (y1 = -z0) and z is the elevation axis. -->
    <visual>
      <origin xyz="0 -0.115 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.17"/></geometry>
      <material name="yoke_dark"/>
    </visual>
    <visual>
      <origin xyz="0 -0.0525 0.0775" rpy="0 0 0"/>
      <geometry><box size="0.04 0.145 0.015"/></geometry>
      <material name="yoke_dark"/>
    </visual>
    <visual>
      <origin xyz="0 -0.0525 -0.0775" rpy="0 0 0"/>
      <geometry><box size="0.04 0.145 0.015"/></geometry>
      <material name="yoke_dark"/>
    </visual>
    <inertial>
      <origin xyz="0.001 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.065" ixy="0" ixz="0" iyy="0.069" iyz="0" izz="0.07"/>
    </inertial>
  </link>

  <joint name="elevation" type="revolute">
    <parent link="azimuth_link"/>
    <child link="elevation_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.9" effort="1.5" velocity="3.0"/>
    <dynamics damping="0.01" friction="0.04"/>
  </joint>

  <link name="elevation_link">
    <!-- In this frame z is the line of sight and y the elevation axis. -->
    <visual>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.075 0.11 0.12"/></geometry>
      <material name="camera_black"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.028" length="0.03"/></geometry>
      <material name="lens_blue"/>
    </visual>
    <inertial>
      <origin xyz="0.001 0 0.004" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.018" ixy="0" ixz="0" iyy="0.024" iyz="0" izz="0.025"/>
    </inertial>
  </link>

  <joint name="camera" type="fixed">
    <parent link="elevation_link"/>
    <child link="camera_link"/>
    <origin xyz="0 0 0.095" rpy="0 -1.5707963267948966 0"/>
  </joint>

  <link name="camera_link"/>
</robot>

<?xml version="1.0"?>
<!-- Generated from data/arms/report2018.toml by `python -m arpa urdf`. Do not edit by hand. -->
<robot name="report2018">
  <material name="aluminium"><color rgba="0.72 0.74 0.78 1.0"/></material>
  <material name="servo"><color rgba="0.12 0.14 0.22 1.0"/></material>
  <material name="pointer"><color rgba="0.92 0.92 0.86 1.0"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.009" rpy="0 0 0"/>
      <mass value="0.36"/>
      <inertia ixx="0.00029052" ixy="0" ixz="0" iyy="0.00029652" iyz="0" izz="0.0005100000000000001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.01"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.01"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.028999999999999998" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.028999999999999998" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
    </collision>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0 0.02678571428571428 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.8853452380952377e-05" ixy="0" ixz="0" iyy="1.0311666666666666e-05" iyz="0" izz="1.2248452380952382e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0.015 0" rpy="3.141592653589793 0 1.5707963267948966"/>
      <geometry><box size="0.03 0.004 0.03"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0 0.015 0" rpy="3.141592653589793 0 1.5707963267948966"/>
      <geometry><box size="0.03 0.004 0.03"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0.03 0" rpy="-1.5707963267948966 -1.5707963267948966 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0 0.03 0" rpy="-1.5707963267948966 -1.5707963267948966 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.06696428571428571 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="9.596666666666667e-06" ixy="0" ixz="0" iyy="3.868157738095238e-05" iyz="0" izz="3.279157738095238e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.075 0.004 0.03"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0.0375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.075 0.004 0.03"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.075 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0.075 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
    </collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.09931818181818182 0 0" rpy="0 0 0"/>
      <mass value="0.055"/>
      <inertia ixx="7.291666666666667e-06" ixy="0" ixz="0" iyy="6.387109848484849e-05" iyz="0" izz="5.928609848484848e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0575 0 0" rpy="0 0 0"/>
      <geometry><box size="0.115 0.004 0.03"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0.0575 0 0" rpy="0 0 0"/>
      <geometry><box size="0.115 0.004 0.03"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.115 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0.115 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
    </collision>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.063875 0 0" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="8.059999999999999e-06" ixy="0" ixz="0" iyy="3.4189062499999995e-05" iyz="0" izz="2.91690625e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0365 0 0" rpy="0 0 0"/>
      <geometry><box size="0.073 0.004 0.03"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0.0365 0 0" rpy="0 0 0"/>
      <geometry><box size="0.073 0.004 0.03"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.073 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0.073 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
    </collision>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.0125 0 0" rpy="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="2.25e-08" ixy="0" ixz="0" iyy="2.7166666666666673e-07" iyz="0" izz="2.7166666666666673e-07"/>
    </inertial>
    <visual>
      <origin xyz="0.0125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.003" length="0.025"/></geometry>
      <material name="pointer"/>
    </visual>
    <collision>
      <origin xyz="0.0125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.003" length="0.025"/></geometry>
    </collision>
  </link>
  <joint name="base_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="1.0" velocity="2.6179938779914944"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.03 0" rpy="-1.5707963267948966 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" effort="1.0" velocity="2.6179938779914944"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.075 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="1.0" velocity="2.6179938779914944"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.115 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="1.0" velocity="2.6179938779914944"/>
  </joint>
  <joint name="pointer" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.073 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="1.0" velocity="2.6179938779914944"/>
  </joint>
  <link name="tip">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="1e-09"/>
    </inertial>
  </link>
  <joint name="tip_fixed" type="fixed">
    <parent link="link5"/>
    <child link="tip"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/>
  </joint>
</robot>

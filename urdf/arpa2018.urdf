<?xml version="1.0"?>
<!-- Generated from data/arms/arpa2018.toml by `python -m arpa urdf`. Do not edit by hand. -->
<robot name="arpa2018">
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
      <origin xyz="0 0 -0.0040714285714285705" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="2.113630952380952e-05" ixy="0" ixz="0" iyy="1.635130952380952e-05" iyz="0" izz="1.0701666666666668e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.018999999999999996" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.03799999999999999"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.018999999999999996" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.03799999999999999"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="-1.5707963267948966 -1.5707963267948966 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="-1.5707963267948966 -1.5707963267948966 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.06160714285714285 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="9.596666666666667e-06" ixy="0" ixz="0" iyy="3.50558630952381e-05" iyz="0" izz="2.9165863095238098e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0345 0 0" rpy="0 0 0"/>
      <geometry><box size="0.069 0.004 0.03"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0.0345 0 0" rpy="0 0 0"/>
      <geometry><box size="0.069 0.004 0.03"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.069 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0.069 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
    </collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.09413636363636363 0 0" rpy="0 0 0"/>
      <mass value="0.055"/>
      <inertia ixx="7.291666666666667e-06" ixy="0" ixz="0" iyy="5.852564393939394e-05" iyz="0" izz="5.3940643939393936e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0545 0 0" rpy="0 0 0"/>
      <geometry><box size="0.109 0.004 0.03"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0.0545 0 0" rpy="0 0 0"/>
      <geometry><box size="0.109 0.004 0.03"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.109 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0.109 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
    </collision>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.0538125 0 0" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="8.059999999999999e-06" ixy="0" ixz="0" iyy="2.7905390624999996e-05" iyz="0" izz="2.2885390625e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.03075 0 0" rpy="0 0 0"/>
      <geometry><box size="0.0615 0.004 0.03"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0.03075 0 0" rpy="0 0 0"/>
      <geometry><box size="0.0615 0.004 0.03"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.0615 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
      <material name="servo"/>
    </visual>
    <collision>
      <origin xyz="0.0615 0 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.038"/></geometry>
    </collision>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.014499999999999999 0 0" rpy="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="2.25e-08" ixy="0" ixz="0" iyy="3.616666666666667e-07" iyz="0" izz="3.616666666666667e-07"/>
    </inertial>
    <visual>
      <origin xyz="0.0145 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.003" length="0.029"/></geometry>
      <material name="pointer"/>
    </visual>
    <collision>
      <origin xyz="0.0145 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.003" length="0.029"/></geometry>
    </collision>
  </link>
  <joint name="base_yaw" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.086" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="1.0" velocity="2.6179938779914944"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" effort="1.0" velocity="2.6179938779914944"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.069 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="1.0" velocity="2.6179938779914944"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.109 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="1.0" velocity="2.6179938779914944"/>
  </joint>
  <joint name="pointer" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.0615 0 0" rpy="0 0 0"/>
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
    <origin xyz="0.029 0 0" rpy="0 0 0"/>
  </joint>
</robot>

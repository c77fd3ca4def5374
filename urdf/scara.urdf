<?xml version="1.0"?>
<!--
  Copyright 2026 The bspline_pnp Authors

  Licensed under the Apache License, Version 2.0 (the "License");
  you may not use this file except in compliance with the License.
  You may obtain a copy of the License at

      http://www.apache.org/licenses/LICENSE-2.0

  Unless required by applicable law or agreed to in writing, software
  distributed under the License is distributed on an "AS IS" BASIS,
  WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
  See the License for the specific language governing permissions and
  limitations under the License.

  A 4-DOF SCARA (R-R-P-R) of the 600 mm reach class: two 0.30 m arms, a 0.20 m quill
  stroke (joint_3 moves the tool down for positive values) and a tool rotation.
  Masses and inertias are estimates for an arm of this size (aluminium links, the
  joint 3/4 drives carried on link_2, 1 kg of tool and payload): each link is a
  slender rod about its centre of mass plus the lumped drives.
-->
<robot name="bspline_pnp_scara">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.2"/>
      <mass value="12.0"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.05"/>
    </inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.40"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" velocity="7.0" effort="60.0"/>
  </joint>
  <link name="link_1">
    <inertial>
      <origin xyz="0.15 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.032" iyz="0" izz="0.032"/>
    </inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.30 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="11.0" effort="30.0"/>
  </joint>
  <link name="link_2">
    <inertial>
      <origin xyz="0.20 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.025" iyz="0" izz="0.025"/>
    </inertial>
  </link>
  <joint name="joint_3" type="prismatic">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.30 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.0" upper="0.20" velocity="1.1" effort="150.0"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0 -0.075"/>
      <mass value="0.5"/>
      <inertia ixx="0.0038" ixy="0" ixz="0" iyy="0.0038" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 -0.15"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28" upper="6.28" velocity="30.0" effort="5.0"/>
  </joint>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0 -0.03"/>
      <mass value="1.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="tool0_joint" type="fixed">
    <parent link="link_4"/>
    <child link="tool0"/>
    <origin xyz="0 0 -0.05"/>
  </joint>
  <link name="tool0"/>
</robot>

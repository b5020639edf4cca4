<?xml version="1.0"?>
<robot name="tiny">
  <link name="world"/>
  <joint name="mount" type="fixed"><parent link="world"/><child link="base_link"/><origin xyz="0 0 0.5" rpy="0 0 1.57"/></joint>
  <link name="base_link"><collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision></link>
  <joint name="rev" type="revolute"><parent link="base_link"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="2"/></joint>
  <link name="arm"><collision><geometry><mesh filename="package://pkg/cube.stl" scale="0.1 0.2 0.3"/></geometry></collision></link>
  <joint name="slide" type="prismatic"><parent link="arm"/><child link="slider"/><origin xyz="1 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.5" effort="1" velocity="0.25"/></joint>
  <link name="slider"><collision><geometry><mesh filename="meshes/cube.stl"/></geometry></collision></link>
  <joint name="spin" type="continuous"><parent link="slider"/><child link="wheel"/><axis xyz="0 0 1"/></joint>
  <link name="wheel"><collision><geometry><cylinder radius="0.1" length="0.05"/></geometry></collision></link>
  <joint name="finger" type="prismatic"><parent link="arm"/><child link="finger_link"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="5"/><mimic joint="slide" multiplier="-2" offset="0.1"/></joint>
  <link name="finger_link"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
</robot>

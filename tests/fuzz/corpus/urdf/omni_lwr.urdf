<?xml version="1.0"?>
<!-- omni_lwr: closerange's built-in robot (SPEC.md §2), written by this project with
     tools/make_omni_lwr.py after the published class data of the KUKA LWR 4 (link lengths
     0.31 m base to shoulder, 0.4 m upper arm, 0.39 m forearm, 0.078 m flange; limits
     ±170/120/170/120/170/120/170 deg; maximum velocities 110/110/128/128/204/184/184 deg/s).
     It is not KUKA's model: the geometry is simplified (capsules, a chamfered box, wheels).
     Platform: omnidirectional, 1.2 x 0.7 m, top 0.6 m above the floor; base_link origin on
     the floor at the platform centre, x forward, z up. The platform's yaw/x/y motion is not
     a URDF joint: configure it under robot.platform in the setup. Do not edit by hand. -->
<robot name="omni_lwr">
  <link name="base_link">
    <collision name="body">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="omni_lwr_meshes/platform_body.stl"/></geometry>
    </collision>
    <collision name="wheel_0">
      <origin xyz="0.42 0.29 0.1" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.1" length="0.08"/></geometry>
    </collision>
    <collision name="wheel_1">
      <origin xyz="0.42 -0.29 0.1" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.1" length="0.08"/></geometry>
    </collision>
    <collision name="wheel_2">
      <origin xyz="-0.42 0.29 0.1" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.1" length="0.08"/></geometry>
    </collision>
    <collision name="wheel_3">
      <origin xyz="-0.42 -0.29 0.1" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.1" length="0.08"/></geometry>
    </collision>
  </link>
  <joint name="lwr_mount" type="fixed">
    <parent link="base_link"/>
    <child link="lwr_link_0"/>
    <origin xyz="0.3 0 0.6" rpy="0 0 0"/>
  </joint>
  <link name="lwr_link_0">
    <collision>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.11"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_1" type="revolute">
    <parent link="lwr_link_0"/>
    <child link="lwr_link_1"/>
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" effort="200" velocity="1.9198621772"/>
  </joint>
  <link name="lwr_link_1">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="omni_lwr_meshes/lwr_link_1.stl"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_2" type="revolute">
    <parent link="lwr_link_1"/>
    <child link="lwr_link_2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951024" upper="2.0943951024" effort="200" velocity="1.9198621772"/>
  </joint>
  <link name="lwr_link_2">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="omni_lwr_meshes/lwr_link_2.stl"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_3" type="revolute">
    <parent link="lwr_link_2"/>
    <child link="lwr_link_3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" effort="200" velocity="2.2340214426"/>
  </joint>
  <link name="lwr_link_3">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="omni_lwr_meshes/lwr_link_3.stl"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_4" type="revolute">
    <parent link="lwr_link_3"/>
    <child link="lwr_link_4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951024" upper="2.0943951024" effort="200" velocity="2.2340214426"/>
  </joint>
  <link name="lwr_link_4">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="omni_lwr_meshes/lwr_link_4.stl"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_5" type="revolute">
    <parent link="lwr_link_4"/>
    <child link="lwr_link_5"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" effort="200" velocity="3.5604716741"/>
  </joint>
  <link name="lwr_link_5">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="omni_lwr_meshes/lwr_link_5.stl"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_6" type="revolute">
    <parent link="lwr_link_5"/>
    <child link="lwr_link_6"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951024" upper="2.0943951024" effort="200" velocity="3.2114058237"/>
  </joint>
  <link name="lwr_link_6">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="omni_lwr_meshes/lwr_link_6.stl"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_7" type="revolute">
    <parent link="lwr_link_6"/>
    <child link="lwr_link_7"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" effort="200" velocity="3.2114058237"/>
  </joint>
  <link name="lwr_link_7">
    <collision>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
    </collision>
  </link>
</robot>

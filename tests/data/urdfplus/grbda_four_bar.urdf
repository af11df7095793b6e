<?xml version="1.0"?>
<!-- A grbda-style planar four-bar linkage in the URDF+ schema (Chignoli et al. 2024: a spanning
     tree, the cut a <loop>), written for hybrid_pin's tests after the shape of grbda's
     robot-models/four_bar.urdf: continuous joints about z, no rpy, every link along its x axis,
     no hp: attribute. Crank a = 0.1 (joint1 at the origin), coupler b = 0.3 (joint2 at the
     crank's end), rocker c = 0.2 (joint3 at d = 0.2 on the base); the cut pins the coupler's
     end to the rocker's end. At the zero configuration all four bars lie on the x axis and the
     loop closes folded (a + b = d + c = 0.4): a dead centre, where the two branches meet and
     J_z is singular. -->
<robot name="grbda_four_bar">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.05 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.1 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0027" iyz="0" izz="0.0027"/>
    </inertial>
  </link>
  <joint name="joint1" type="continuous" independent="true">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="joint2" type="continuous" independent="false">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.1 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="joint3" type="continuous" independent="false">
    <parent link="base_link"/>
    <child link="link3"/>
    <origin xyz="0.2 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <loop name="constraint1" type="revolute">
    <predecessor link="link3"><origin xyz="0.2 0.0 0.0"/></predecessor>
    <successor link="link2"><origin xyz="0.3 0.0 0.0"/></successor>
    <axis xyz="0 0 1"/>
  </loop>
</robot>

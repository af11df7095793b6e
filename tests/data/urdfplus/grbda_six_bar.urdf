<?xml version="1.0"?>
<!-- A grbda-style planar six-bar linkage in the URDF+ schema (Chignoli et al. 2024: a spanning
     tree, the cut a <loop>), written for hybrid_pin's tests after the shape of grbda's
     robot-models/six_bar.urdf: a serial chain of three links (joint1-3, independent by the
     URDF+ rule: no attribute reads true) and a two-link dyad (joint4-5, dependent) from the
     same base point, the cut pinning the chain's end to the dyad's end; continuous joints
     about z, no rpy, every link along its x axis, no hp: attribute. Chain 0.1 + 0.2 + 0.3,
     dyad 0.4 + 0.2: at the zero configuration both reach x = 0.6 stretched out, the dyad fully
     extended: a dead centre, where the two branches of the dyad meet and J_z is singular. -->
<robot name="grbda_six_bar">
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
      <origin xyz="0.1 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.15 0 0"/>
      <mass value="0.7"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0053" iyz="0" izz="0.0053"/>
    </inertial>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.2 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.012"/>
    </inertial>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0.1 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="joint1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.1 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="joint3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.2 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="joint4" type="continuous" independent="false">
    <parent link="base_link"/>
    <child link="link4"/>
    <origin xyz="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="joint5" type="continuous" independent="false">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.4 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <loop name="constraint1" type="revolute">
    <predecessor link="link3"><origin xyz="0.3 0.0 0.0"/></predecessor>
    <successor link="link5"><origin xyz="0.2 0.0 0.0"/></successor>
    <axis xyz="0 0 1"/>
  </loop>
</robot>

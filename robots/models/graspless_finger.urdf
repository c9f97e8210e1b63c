<?xml version="1.0"?>
<!-- graspless_finger: a 3-DoF finger (yaw, then two pitch joints), 0.12 m links, a 10 mm tip.
     The frame "tip" is the centre of the tip sphere (radius 10 mm).
     Primitive shapes only (visuals the same as the collisions), so the package needs no meshes. Units: m, kg, rad. -->
<robot name="graspless_finger">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.5"/><inertia ixx="3e-4" iyy="3e-4" izz="3e-4" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.03" length="0.04"/></geometry></collision>
    <visual><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.03" length="0.04"/></geometry><material name="steel"><color rgba="0.55 0.58 0.62 1"/></material></visual>
  </link>
  <joint name="yaw" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0.04"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="5" velocity="5"/>
  </joint>
  <link name="shoulder_link">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.1"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="shoulder_link"/><child link="upper_link"/>
    <origin xyz="0 0 0.02"/><axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="1.8" effort="5" velocity="5"/>
  </joint>
  <link name="upper_link">
    <inertial><origin xyz="0 0 0.06"/><mass value="0.1"/><inertia ixx="1.2e-4" iyy="1.2e-4" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.06"/><geometry><cylinder radius="0.012" length="0.09"/></geometry></collision>
    <visual><origin xyz="0 0 0.06"/><geometry><cylinder radius="0.012" length="0.09"/></geometry><material name="steel"><color rgba="0.55 0.58 0.62 1"/></material></visual>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_link"/><child link="lower_link"/>
    <origin xyz="0 0 0.12"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="5" velocity="5"/>
  </joint>
  <link name="lower_link">
    <inertial><origin xyz="0 0 0.06"/><mass value="0.08"/><inertia ixx="1e-4" iyy="1e-4" izz="8e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.055"/><geometry><cylinder radius="0.01" length="0.09"/></geometry></collision>
    <visual><origin xyz="0 0 0.055"/><geometry><cylinder radius="0.01" length="0.09"/></geometry><material name="steel"><color rgba="0.55 0.58 0.62 1"/></material></visual>
    <collision><origin xyz="0 0 0.11"/><geometry><sphere radius="0.01"/></geometry></collision>
    <visual><origin xyz="0 0 0.11"/><geometry><sphere radius="0.01"/></geometry><material name="steel"><color rgba="0.55 0.58 0.62 1"/></material></visual>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="lower_link"/><child link="tip"/>
    <origin xyz="0 0 0.11"/>
  </joint>
  <link name="tip"/>
</robot>

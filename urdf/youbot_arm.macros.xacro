<?xml version="1.0"?>
<!--
  Building blocks for the youBot arm model (urdf/youbot_arm.urdf.xacro).

  Every link is drawn with one primitive shape (box or cylinder).  The same
  shape is used for the visual and the collision geometry, and the inertia
  tensor is that of a solid body of uniform density with that shape, so one
  set of numbers describes what is drawn, what collides and what is simulated.

  Units: metres, kilograms, radians.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">

  <!-- ============================ materials ============================ -->
  <material name="Orange">
    <color rgba="1.0 0.42 0.0 1.0"/>
  </material>
  <material name="Grey">
    <color rgba="0.72 0.72 0.72 1.0"/>
  </material>
  <material name="DarkGrey">
    <color rgba="0.28 0.28 0.28 1.0"/>
  </material>
  <material name="Black">
    <color rgba="0.05 0.05 0.05 1.0"/>
  </material>

  <!-- ============================ inertials ============================ -->

  <!-- Solid box of edge lengths (x, y, z) centred at (cx, cy, cz), axes aligned with the link frame. -->
  <xacro:macro name="box_inertial" params="mass x y z cx:=0 cy:=0 cz:=0">
    <inertial>
      <origin xyz="${cx} ${cy} ${cz}" rpy="0 0 0"/>
      <mass value="${mass}"/>
      <inertia ixx="${mass * (y*y + z*z) / 12.0}" ixy="0" ixz="0"
               iyy="${mass * (x*x + z*z) / 12.0}" iyz="0"
               izz="${mass * (x*x + y*y) / 12.0}"/>
    </inertial>
  </xacro:macro>

  <!-- Solid cylinder of the given radius and length, its axis along the link z axis, centred at (cx, cy, cz). -->
  <xacro:macro name="cylinder_inertial" params="mass radius length cx:=0 cy:=0 cz:=0">
    <inertial>
      <origin xyz="${cx} ${cy} ${cz}" rpy="0 0 0"/>
      <mass value="${mass}"/>
      <inertia ixx="${mass * (3.0*radius*radius + length*length) / 12.0}" ixy="0" ixz="0"
               iyy="${mass * (3.0*radius*radius + length*length) / 12.0}" iyz="0"
               izz="${mass * radius*radius / 2.0}"/>
    </inertial>
  </xacro:macro>

  <!-- ============================== links ============================== -->

  <!-- A link drawn as one box of size (x, y, z) centred at (cx, cy, cz) in the link frame. -->
  <xacro:macro name="box_link" params="name mass material x y z cx:=0 cy:=0 cz:=0">
    <link name="${name}">
      <xacro:box_inertial mass="${mass}" x="${x}" y="${y}" z="${z}" cx="${cx}" cy="${cy}" cz="${cz}"/>
      <visual>
        <origin xyz="${cx} ${cy} ${cz}" rpy="0 0 0"/>
        <geometry>
          <box size="${x} ${y} ${z}"/>
        </geometry>
        <material name="${material}"/>
      </visual>
      <collision>
        <origin xyz="${cx} ${cy} ${cz}" rpy="0 0 0"/>
        <geometry>
          <box size="${x} ${y} ${z}"/>
        </geometry>
      </collision>
    </link>
  </xacro:macro>

  <!-- A link drawn as one upright cylinder (axis along the link z axis) around the vertical line
       x = cx, y = cy, spanning z_start <= z <= z_end in the link frame. -->
  <xacro:macro name="cylinder_link" params="name mass material radius z_start z_end cx:=0 cy:=0">
    <xacro:property name="length" value="${z_end - z_start}"/>
    <xacro:property name="cz" value="${(z_start + z_end) / 2.0}"/>
    <link name="${name}">
      <xacro:cylinder_inertial mass="${mass}" radius="${radius}" length="${length}" cx="${cx}" cy="${cy}" cz="${cz}"/>
      <visual>
        <origin xyz="${cx} ${cy} ${cz}" rpy="0 0 0"/>
        <geometry>
          <cylinder radius="${radius}" length="${length}"/>
        </geometry>
        <material name="${material}"/>
      </visual>
      <collision>
        <origin xyz="${cx} ${cy} ${cz}" rpy="0 0 0"/>
        <geometry>
          <cylinder radius="${radius}" length="${length}"/>
        </geometry>
      </collision>
    </link>
  </xacro:macro>

  <!-- An arm segment: a box of cross-section width (x) by depth (y), set off by y_offset along the
       link y axis (the pitch axis, so the box stays on the joint axis), and spanning
       z_start <= z <= z_end along the link z axis, i.e. from this link's joint towards the next one. -->
  <xacro:macro name="segment_link" params="name mass material width depth z_start z_end y_offset:=0">
    <xacro:box_link name="${name}" mass="${mass}" material="${material}"
                    x="${width}" y="${depth}" z="${z_end - z_start}"
                    cx="0" cy="${y_offset}" cz="${(z_start + z_end) / 2.0}"/>
  </xacro:macro>

  <!-- ============================== joints ============================= -->

  <!-- A revolute joint of the arm.  xyz/rpy: pose of the child frame in the parent frame at q = 0;
       axis: rotation axis in the child frame; lower/upper in rad, effort in N m, velocity in rad/s. -->
  <xacro:macro name="arm_revolute_joint" params="name parent child xyz rpy axis lower upper effort velocity">
    <joint name="${name}" type="revolute">
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <parent link="${parent}"/>
      <child link="${child}"/>
      <axis xyz="${axis}"/>
      <dynamics damping="1.0" friction="1.0"/>
      <limit lower="${lower}" upper="${upper}" effort="${effort}" velocity="${velocity}"/>
    </joint>
  </xacro:macro>

  <!-- ============================== gripper ============================ -->

  <!-- One gripper finger: a prismatic joint on the palm and the finger link.
       side: "l" or "r"; y: lateral position of the finger joint on the palm;
       yaw: rotation of the finger frame about the palm z axis.  Both fingers slide along their own
       -y axis, so with the left finger turned by pi both move outwards (open) as q grows.
       The finger is drawn as a slim box whose inner face lies on the finger joint origin, rising
       finger_length along z from the palm. -->
  <xacro:macro name="youbot_finger" params="prefix side y yaw">
    <joint name="${prefix}gripper_finger_joint_${side}" type="prismatic">
      <origin xyz="${finger_x} ${y} ${finger_z}" rpy="0 0 ${yaw}"/>
      <parent link="${prefix}gripper_palm_link"/>
      <child link="${prefix}gripper_finger_link_${side}"/>
      <axis xyz="0 -1 0"/>
      <dynamics damping="1.0" friction="1.0"/>
      <limit lower="0" upper="${finger_stroke}" effort="${finger_effort}" velocity="${finger_velocity}"/>
    </joint>
    <xacro:box_link name="${prefix}gripper_finger_link_${side}" mass="${finger_mass}" material="Black"
                    x="${finger_width}" y="${finger_thickness}" z="${finger_length}"
                    cx="0" cy="${-finger_thickness / 2.0}" cz="${finger_length / 2.0}"/>
  </xacro:macro>

</robot>

<?xml version="1.0"?>
<!--
  KUKA youBot 5-DOF arm with its two-finger gripper, drawn with primitive shapes.

  Expand with:   xacro urdf/youbot_arm.urdf.xacro > youbot_arm.urdf
  Optional arg:  prefix:=<text>  prepended to every link and joint name (default: none).

  Kinematic tree (frames as in the youBot description):
    base_link -(fixed)- arm_link_0 -(arm_joint_1)- arm_link_1 -(arm_joint_2)- arm_link_2
      -(arm_joint_3)- arm_link_3 -(arm_joint_4)- arm_link_4 -(arm_joint_5)- arm_link_5
      arm_link_5 -(fixed)- arm_link_ee
      arm_link_5 -(fixed)- gripper_palm_link -(prismatic)- gripper_finger_link_l / _r

  Joint angle convention: every joint range starts at 0 (one mechanical end stop) and each revolute
  joint frame carries a fixed offset rotation, so the straight-up ("candle") pose, in which all arm
  link frames are parallel to base_link, is q = (170, 65, -146, 102.5, 167.5) degrees.

  Units: metres, kilograms, radians, N / N m, m/s / rad/s.
-->
<robot name="youbot" xmlns:xacro="http://www.ros.org/wiki/xacro">

  <xacro:arg name="prefix" default=""/>
  <xacro:property name="prefix" value="$(arg prefix)"/>

  <xacro:include filename="youbot_arm.macros.xacro"/>

  <!-- ======================= kinematic parameters ====================== -->

  <!-- arm foot: arm_link_0 sits base_height above base_link and is set back along -x by
       joint_1_x, so the axis of joint 1 passes through the base_link origin -->
  <xacro:property name="base_height" value="0.030"/>
  <xacro:property name="joint_1_x" value="0.024"/>
  <xacro:property name="joint_1_z" value="0.096"/>

  <!-- shoulder (joint 2) position on the turret (arm_link_1) -->
  <xacro:property name="joint_2_x" value="0.033"/>
  <xacro:property name="joint_2_z" value="0.019"/>

  <!-- segment lengths: distance along the link z axis from a joint to the next one -->
  <xacro:property name="link_2_length" value="0.155"/>  <!-- shoulder to elbow -->
  <xacro:property name="link_3_length" value="0.135"/>  <!-- elbow to wrist pitch -->
  <xacro:property name="link_4_length" value="0.130"/>  <!-- wrist pitch to wrist roll -->
  <xacro:property name="joint_5_x" value="-0.002"/>      <!-- small lateral offset of the wrist roll axis -->
  <xacro:property name="ee_length" value="0.055"/>      <!-- wrist roll frame to the end-effector frame -->

  <!-- joint offsets and ranges, in degrees (converted where used as deg*pi/180) -->
  <xacro:property name="joint_1_offset_deg" value="170"/>      <!-- yaw of arm_link_1 at q1 = 0 -->
  <xacro:property name="joint_1_half_range_deg" value="169"/>  <!-- q1 in [0, 2*169] deg -->
  <xacro:property name="joint_2_offset_deg" value="65"/>       <!-- shoulder leans back 65 deg at q2 = 0 -->
  <xacro:property name="joint_2_forward_deg" value="90"/>      <!-- q2 in [0, 65 + 90] deg -->
  <xacro:property name="joint_3_offset_deg" value="146"/>      <!-- elbow folded 146 deg at q3 = 0 -->
  <xacro:property name="joint_3_back_deg" value="151"/>        <!-- q3 in [-(146 + 151), 0] deg -->
  <xacro:property name="joint_4_offset_deg" value="102.5"/>    <!-- wrist pitched -102.5 deg at q4 = 0 -->
  <xacro:property name="joint_4_half_range_deg" value="102.5"/><!-- q4 in [0, 2*102.5] deg -->
  <xacro:property name="joint_5_offset_deg" value="167.5"/>    <!-- wrist roll of 167.5 deg at q5 = 0 -->
  <xacro:property name="joint_5_half_range_deg" value="167.5"/><!-- q5 in [0, 2*167.5] deg -->

  <!-- actuator limits -->
  <xacro:property name="joint_velocity" value="${pi/2}"/>  <!-- rad/s, all arm joints -->
  <xacro:property name="joint_1_effort" value="9.5"/>
  <xacro:property name="joint_2_effort" value="9.5"/>
  <xacro:property name="joint_3_effort" value="6"/>
  <xacro:property name="joint_4_effort" value="2"/>
  <xacro:property name="joint_5_effort" value="1"/>

  <!-- gripper: finger joints on the palm (arm_link_5 frame), stroke per finger -->
  <xacro:property name="finger_x" value="0.004"/>
  <xacro:property name="finger_y" value="0.008"/>
  <xacro:property name="finger_z" value="0.046"/>
  <xacro:property name="finger_stroke" value="0.0115"/>   <!-- m -->
  <xacro:property name="finger_effort" value="1"/>        <!-- N -->
  <xacro:property name="finger_velocity" value="0.1"/>    <!-- m/s -->

  <!-- ===================== drawn shapes and masses ===================== -->
  <!-- (shape sizes are a likeness of the real arm; masses are the youBot link masses) -->
  <xacro:property name="base_plate_size" value="0.16"/>
  <xacro:property name="link_0_radius" value="0.07"/>
  <xacro:property name="link_0_height" value="0.08"/>
  <xacro:property name="link_0_mass" value="0.845"/>
  <xacro:property name="link_1_radius" value="0.06"/>
  <xacro:property name="link_1_mass" value="2.412"/>
  <xacro:property name="link_2_width" value="0.05"/>
  <xacro:property name="link_2_mass" value="1.155"/>
  <xacro:property name="link_3_width" value="0.045"/>
  <xacro:property name="link_3_mass" value="0.934"/>
  <xacro:property name="link_4_width" value="0.045"/>
  <xacro:property name="link_4_depth" value="0.06"/>
  <xacro:property name="link_4_mass" value="0.877"/>
  <xacro:property name="link_5_radius" value="0.03"/>
  <xacro:property name="link_5_mass" value="0.251"/>
  <xacro:property name="palm_bottom" value="0.012"/>      <!-- palm box spans palm_bottom .. finger_z along z -->
  <xacro:property name="palm_width" value="0.05"/>
  <xacro:property name="palm_span" value="0.09"/>
  <xacro:property name="palm_mass" value="0.1"/>
  <xacro:property name="finger_width" value="0.016"/>
  <xacro:property name="finger_thickness" value="0.008"/>
  <xacro:property name="finger_length" value="0.04"/>
  <xacro:property name="finger_mass" value="0.01"/>

  <!-- ============================== links and joints =================== -->

  <!-- base_link: the plate the arm is mounted on.  It is the fixed root of the tree, so it carries
       no inertial (a root inertia is ignored by KDL-based tools). -->
  <link name="${prefix}base_link">
    <visual>
      <origin xyz="0 0 ${base_height / 2.0}" rpy="0 0 0"/>
      <geometry>
        <box size="${base_plate_size} ${base_plate_size} ${base_height}"/>
      </geometry>
      <material name="DarkGrey"/>
    </visual>
    <collision>
      <origin xyz="0 0 ${base_height / 2.0}" rpy="0 0 0"/>
      <geometry>
        <box size="${base_plate_size} ${base_plate_size} ${base_height}"/>
      </geometry>
    </collision>
  </link>

  <!-- arm_joint_0: fixed mount of the arm base (arm_link_0) on the plate -->
  <joint name="${prefix}arm_joint_0" type="fixed">
    <origin xyz="${-joint_1_x} 0 ${base_height}" rpy="0 0 0"/>
    <parent link="${prefix}base_link"/>
    <child link="${prefix}arm_link_0"/>
  </joint>

  <!-- arm_link_0: the stationary arm base, a drum under the turret -->
  <xacro:cylinder_link name="${prefix}arm_link_0" mass="${link_0_mass}" material="DarkGrey"
                       radius="${link_0_radius}" z_start="0" z_end="${link_0_height}" cx="${joint_1_x}"/>

  <!-- arm_joint_1: base rotation (turret yaw) about -z -->
  <xacro:arm_revolute_joint name="${prefix}arm_joint_1" parent="${prefix}arm_link_0" child="${prefix}arm_link_1"
      xyz="${joint_1_x} 0 ${joint_1_z}" rpy="0 0 ${joint_1_offset_deg*pi/180}" axis="0 0 -1"
      lower="0" upper="${2*joint_1_half_range_deg*pi/180}"
      effort="${joint_1_effort}" velocity="${joint_velocity}"/>

  <!-- arm_link_1: the turret -->
  <xacro:cylinder_link name="${prefix}arm_link_1" mass="${link_1_mass}" material="Orange"
                       radius="${link_1_radius}" z_start="${link_0_height - joint_1_z}" z_end="${joint_2_z + 0.03}"/>

  <!-- arm_joint_2: shoulder pitch about y -->
  <xacro:arm_revolute_joint name="${prefix}arm_joint_2" parent="${prefix}arm_link_1" child="${prefix}arm_link_2"
      xyz="${joint_2_x} 0 ${joint_2_z}" rpy="0 ${-joint_2_offset_deg*pi/180} 0" axis="0 1 0"
      lower="0" upper="${(joint_2_offset_deg + joint_2_forward_deg)*pi/180}"
      effort="${joint_2_effort}" velocity="${joint_velocity}"/>

  <!-- arm_link_2: upper arm, shoulder to elbow (beside the axis line, so link 3 can fold past it) -->
  <xacro:segment_link name="${prefix}arm_link_2" mass="${link_2_mass}" material="Orange"
                      width="${link_2_width}" depth="${link_2_width}" y_offset="${-link_2_width / 2.0}"
                      z_start="${-0.6 * link_2_width}" z_end="${link_2_length + 0.6 * link_2_width}"/>

  <!-- arm_joint_3: elbow pitch about y -->
  <xacro:arm_revolute_joint name="${prefix}arm_joint_3" parent="${prefix}arm_link_2" child="${prefix}arm_link_3"
      xyz="0 0 ${link_2_length}" rpy="0 ${joint_3_offset_deg*pi/180} 0" axis="0 1 0"
      lower="${-(joint_3_offset_deg + joint_3_back_deg)*pi/180}" upper="0"
      effort="${joint_3_effort}" velocity="${joint_velocity}"/>

  <!-- arm_link_3: forearm, elbow to wrist (on the other side of the axis line) -->
  <xacro:segment_link name="${prefix}arm_link_3" mass="${link_3_mass}" material="Orange"
                      width="${link_3_width}" depth="${link_3_width}" y_offset="${link_3_width / 2.0}"
                      z_start="${-0.55 * link_3_width}" z_end="${link_3_length + 0.55 * link_3_width}"/>

  <!-- arm_joint_4: wrist pitch about y -->
  <xacro:arm_revolute_joint name="${prefix}arm_joint_4" parent="${prefix}arm_link_3" child="${prefix}arm_link_4"
      xyz="0 0 ${link_3_length}" rpy="0 ${-joint_4_offset_deg*pi/180} 0" axis="0 1 0"
      lower="0" upper="${2*joint_4_half_range_deg*pi/180}"
      effort="${joint_4_effort}" velocity="${joint_velocity}"/>

  <!-- arm_link_4: wrist body, wrist pitch to the wrist roll flange -->
  <xacro:segment_link name="${prefix}arm_link_4" mass="${link_4_mass}" material="Orange"
                      width="${link_4_width}" depth="${link_4_depth}"
                      z_start="${-0.55 * link_4_width}" z_end="${link_4_length - 0.02}"/>

  <!-- arm_joint_5: wrist roll about -z -->
  <xacro:arm_revolute_joint name="${prefix}arm_joint_5" parent="${prefix}arm_link_4" child="${prefix}arm_link_5"
      xyz="${joint_5_x} 0 ${link_4_length}" rpy="0 0 ${joint_5_offset_deg*pi/180}" axis="0 0 -1"
      lower="0" upper="${2*joint_5_half_range_deg*pi/180}"
      effort="${joint_5_effort}" velocity="${joint_velocity}"/>

  <!-- arm_link_5: the rotating wrist flange -->
  <xacro:cylinder_link name="${prefix}arm_link_5" mass="${link_5_mass}" material="Grey"
                       radius="${link_5_radius}" z_start="-0.02" z_end="${palm_bottom}"/>

  <!-- arm_joint_ee: fixed end-effector frame between the fingers -->
  <joint name="${prefix}arm_joint_ee" type="fixed">
    <origin xyz="0 0 ${ee_length}" rpy="0 0 0"/>
    <parent link="${prefix}arm_link_5"/>
    <child link="${prefix}arm_link_ee"/>
  </joint>
  <link name="${prefix}arm_link_ee"/>

  <!-- gripper_palm_joint: the gripper palm is fixed to the wrist flange (same frame) -->
  <joint name="${prefix}gripper_palm_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="${prefix}arm_link_5"/>
    <child link="${prefix}gripper_palm_link"/>
  </joint>

  <!-- gripper_palm_link: palm box between the flange and the finger roots -->
  <xacro:box_link name="${prefix}gripper_palm_link" mass="${palm_mass}" material="Black"
                  x="${palm_width}" y="${palm_span}" z="${finger_z - palm_bottom}"
                  cz="${(palm_bottom + finger_z) / 2.0}"/>

  <!-- gripper_finger_joint_l / _r: the two fingers, each sliding outwards by up to finger_stroke -->
  <xacro:youbot_finger prefix="${prefix}" side="l" y="${finger_y}" yaw="${pi}"/>
  <xacro:youbot_finger prefix="${prefix}" side="r" y="${-finger_y}" yaw="0"/>

</robot>

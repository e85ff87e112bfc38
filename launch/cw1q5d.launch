<?xml version="1.0"?>
<!--
  Coursework Q5d: the youBot arm's DH frames A1..A5 from the model derived from the URDF ("5d").

  Runs robot_state_publisher on the youBot xacro, the fkine node (fkine_5d: joint_states ->
  tf base_link -> A1 .. A5, stamped with the message stamp) and, optionally, rosbag play, a
  joint-slider window and rviz.  robot_state_publisher reads /joint_states through
  joint_state_guard (/joint_states -> /joint_states_valid, the joints with finite positions
  only), so that no NaN or infinity it would forward reaches /tf.

    roslaunch cw1 cw1q5d.launch                      bundled bag in a loop, rviz
    roslaunch cw1 cw1q5d.launch rviz:=false          headless
    roslaunch cw1 cw1q5d.launch play_bag:=false      live /joint_states (URDF readings), wall clock
    roslaunch cw1 cw1q5d.launch gui:=true            joint sliders instead of the bag, wall clock
    roslaunch cw1 cw1q5d.launch bag:=/path/other.bag loop:=false rate:=0.5
-->
<launch>
  <arg name="gui" default="false"
       doc="true: a slider window (joint_sliders) publishes /joint_states; no bag, no use_sim_time"/>
  <arg name="play_bag" default="true"
       doc="true: play 'bag' with its clock (use_sim_time), unless gui; false: listen to live /joint_states"/>
  <arg name="bag" default="$(find cw1)/data/youbot_5d.bag"
       doc="bag with sensor_msgs/JointState (URDF readings) on /joint_states"/>
  <arg name="loop" default="true" doc="replay the bag from its start when it ends"/>
  <arg name="rate" default="1.0" doc="playback speed factor of the bag"/>
  <arg name="rviz" default="true" doc="start rviz with 'rviz_config'"/>
  <arg name="rviz_config" default="$(find cw1)/launch/cw1q5d.rviz" doc="rviz configuration file"/>
  <arg name="guard" default="true"
       doc="feed robot_state_publisher through joint_state_guard; false only to measure what it costs"/>

  <!-- the sliders replace the bag: gui:=true alone is enough -->
  <arg name="use_bag" value="$(eval arg('play_bag') and not arg('gui'))"/>
  <arg name="rsp_joint_states" value="$(eval '/joint_states_valid' if arg('guard') else '/joint_states')"/>

  <!-- the bag's clock drives ROS time, so the bag's stamps are 'now' for every node -->
  <param if="$(arg use_bag)" name="use_sim_time" value="true"/>

  <param name="robot_description" command="xacro $(find cw1)/urdf/youbot_arm.urdf.xacro"/>

  <node if="$(arg guard)" pkg="cw1" type="joint_state_guard.py" name="joint_state_guard"
        output="screen" respawn="true">
    <remap from="joint_states" to="/joint_states"/>
    <remap from="joint_states_valid" to="/joint_states_valid"/>
  </node>

  <!-- publish_frequency only caps the rate; 1000 Hz keeps every bag stamp -->
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher">
    <param name="publish_frequency" value="1000.0"/>
    <remap from="joint_states" to="$(arg rsp_joint_states)"/>
  </node>

  <node pkg="cw1" type="cw1q5d_node.py" name="fkine_5d" output="screen" respawn="true"/>

  <group if="$(arg use_bag)">
    <node if="$(arg loop)" pkg="rosbag" type="play" name="bag_player"
          args="--clock --loop --rate=$(arg rate) $(arg bag)"/>
    <node unless="$(arg loop)" pkg="rosbag" type="play" name="bag_player"
          args="--clock --rate=$(arg rate) $(arg bag)"/>
  </group>

  <!-- URDF readings from a slider per joint; they start at a bent pose in which the frames
       stand apart (joint_state_publisher's zeros; a zero there means "not set") -->
  <node if="$(arg gui)" pkg="cw1" type="joint_sliders.py" name="joint_sliders">
    <rosparam command="load" file="$(find cw1)/launch/sliders.yaml"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(arg rviz_config)"/>
</launch>

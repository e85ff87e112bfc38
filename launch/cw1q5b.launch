<?xml version="1.0"?>
<!--
  Coursework Q5b: DH frames A1..A5 of the coursework's simplified youBot arm (model "5b", its
  joint readings are the DH joint variables: zero = the arm straight up).

  The fkine node (fkine_5b) reads the 5b readings on /joint_states and broadcasts
  base_link -> A1 .. A5 stamped with the message stamp.  robot_state_publisher draws the youBot
  model from URDF readings on 'robot_joint_states' (default /youbot/joint_states), read through
  joint_state_guard (-> <robot_joint_states>_valid, the joints with finite positions only), so
  that no NaN or infinity it would forward reaches /tf.  The bundled bag carries the same motion
  on both topics, so the model and the frames move together.  With gui:=true a slider window
  publishes the URDF readings and readings_5b converts them into 5b readings on /joint_states
  (the mapping the bag was made with).

    roslaunch cw1 cw1q5b.launch                      bundled bag in a loop, rviz
    roslaunch cw1 cw1q5b.launch rviz:=false          headless
    roslaunch cw1 cw1q5b.launch play_bag:=false      live topics, wall clock
    roslaunch cw1 cw1q5b.launch gui:=true            joint sliders instead of the bag, wall clock
-->
<launch>
  <arg name="gui" default="false"
       doc="true: a slider window (joint_sliders) publishes URDF readings on 'robot_joint_states' and readings_5b the 5b readings on /joint_states; no bag, no use_sim_time"/>
  <arg name="play_bag" default="true"
       doc="true: play 'bag' with its clock (use_sim_time), unless gui; false: listen to live topics"/>
  <arg name="bag" default="$(find cw1)/data/youbot_5b.bag"
       doc="bag with 5b readings on /joint_states and URDF readings on /youbot/joint_states"/>
  <arg name="loop" default="true" doc="replay the bag from its start when it ends"/>
  <arg name="rate" default="1.0" doc="playback speed factor of the bag"/>
  <arg name="robot_joint_states" default="/youbot/joint_states"
       doc="topic of the URDF joint readings that robot_state_publisher draws"/>
  <arg name="rviz" default="true" doc="start rviz with 'rviz_config'"/>
  <arg name="rviz_config" default="$(find cw1)/launch/cw1q5b.rviz" doc="rviz configuration file"/>
  <arg name="guard" default="true"
       doc="feed robot_state_publisher through joint_state_guard; false only to measure what it costs"/>

  <!-- the sliders replace the bag: gui:=true alone is enough -->
  <arg name="use_bag" value="$(eval arg('play_bag') and not arg('gui'))"/>
  <arg name="rsp_joint_states"
       value="$(eval arg('robot_joint_states') + '_valid' if arg('guard') else arg('robot_joint_states'))"/>

  <param if="$(arg use_bag)" name="use_sim_time" value="true"/>

  <param name="robot_description" command="xacro $(find cw1)/urdf/youbot_arm.urdf.xacro"/>

  <node if="$(arg guard)" pkg="cw1" type="joint_state_guard.py" name="joint_state_guard"
        output="screen" respawn="true">
    <remap from="joint_states" to="$(arg robot_joint_states)"/>
    <remap from="joint_states_valid" to="$(arg rsp_joint_states)"/>
  </node>

  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher">
    <param name="publish_frequency" value="1000.0"/>
    <remap from="joint_states" to="$(arg rsp_joint_states)"/>
  </node>

  <node pkg="cw1" type="cw1q5b_node.py" name="fkine_5b" output="screen" respawn="true"/>

  <group if="$(arg use_bag)">
    <node if="$(arg loop)" pkg="rosbag" type="play" name="bag_player"
          args="--clock --loop --rate=$(arg rate) $(arg bag)"/>
    <node unless="$(arg loop)" pkg="rosbag" type="play" name="bag_player"
          args="--clock --rate=$(arg rate) $(arg bag)"/>
  </group>

  <group if="$(arg gui)">
    <!-- URDF readings from a slider per joint, starting at a bent pose (launch/sliders.yaml) -->
    <node pkg="cw1" type="joint_sliders.py" name="joint_sliders">
      <rosparam command="load" file="$(find cw1)/launch/sliders.yaml"/>
      <remap from="joint_states" to="$(arg robot_joint_states)"/>
    </node>
    <!-- ... and the simplified arm's readings of the same pose for fkine_5b -->
    <node pkg="cw1" type="readings_5b_node.py" name="readings_5b" output="screen" respawn="true">
      <remap from="urdf_joint_states" to="$(arg robot_joint_states)"/>
      <remap from="joint_states" to="/joint_states"/>
    </node>
  </group>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(arg rviz_config)"/>
</launch>

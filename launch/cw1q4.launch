<launch>
  <!-- The rotation-conversion services of coursework Q4:
       /quat2zyx, /quat2rodrigues and /rotmat2quat, served by one node. -->
  <arg name="respawn" default="true" doc="restart the node if it ever dies"/>
  <node pkg="cw1" type="cw1q4_node.py" name="rotation_converter" output="screen"
        respawn="$(arg respawn)"/>
</launch>

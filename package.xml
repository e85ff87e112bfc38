<?xml version="1.0"?>
<package format="3">
  <name>cw1</name>
  <version>0.1.0</version>
  <description>
    Rotation representations and forward kinematics of the KUKA youBot 5-DOF arm:
    rotation conversion services (quaternion to Z-Y-X Euler angles, to rotation
    vector, rotation matrix to quaternion), a standard-DH kinematics library, an
    fkine node broadcasting the DH frames A1..A5 through tf2, a youBot arm xacro,
    and a tool that derives DH parameters from a URDF.
  </description>
  <maintainer email="cw1-maintainers@example.com">cw1 maintainers</maintainer>
  <license>MIT</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>

  <!-- the nodes, the launch files and the tools (scripts/) -->
  <exec_depend>joint_state_publisher_gui</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>roslib</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>rosservice</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>urdfdom_py</exec_depend>
  <exec_depend>xacro</exec_depend>
  <!-- scripts/grade_cohort.py: its sandbox, its progress bar, and what the C++ nodes of older
       templates need to build (roscpp, tf2_eigen, Eigen) -->
  <exec_depend>bubblewrap</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-markdown</exec_depend>
  <exec_depend>eigen</exec_depend>
  <exec_depend>roscpp</exec_depend>
  <exec_depend>tf2_eigen</exec_depend>
  <!-- scripts/demo.py (make demo) and scripts/make_bag.py -->
  <exec_depend>genpy</exec_depend>
  <exec_depend>graphviz</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>rosgraph</exec_depend>
  <exec_depend>tf2_tools</exec_depend>
  <exec_depend>xvfb</exec_depend>

  <!-- test/unit (pytest), test/ros (rostest) -->
  <test_depend>liburdfdom-tools</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-mpmath</test_depend>
  <test_depend>python3-pykdl</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-rospkg</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>xdotool</test_depend>
</package>

cmake_minimum_required(VERSION 3.0.2)
project(cw1)

find_package(catkin REQUIRED COMPONENTS
  message_generation
  std_msgs
  geometry_msgs
  sensor_msgs
)

# The pure library (cw1/) and the ROS adapters (src/cw1_ros/), see setup.py.
catkin_python_setup()

add_service_files(
  FILES
  quat2zyx.srv
  quat2rodrigues.srv
  rotmat2quat.srv
)

generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs sensor_msgs)

# Node programs and tools. catkin writes each one a devel-space wrapper that runs
# it with PYTHON_EXECUTABLE (the Makefile passes /usr/bin/python3).
catkin_install_python(PROGRAMS
  src/cw1q4_node.py
  src/cw1q5b_node.py
  src/cw1q5d_node.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

install(DIRECTORY launch urdf data
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # Every rostest launch file under test/ros/ is one rostest target.
  file(GLOB CW1_ROSTESTS RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/ros/*.test)
  list(SORT CW1_ROSTESTS)
  foreach(cw1_rostest ${CW1_ROSTESTS})
    add_rostest(${cw1_rostest})
  endforeach()
endif()

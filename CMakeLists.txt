cmake_minimum_required(VERSION 3.0.2)
project(cw1)

find_package(catkin REQUIRED COMPONENTS
  geometry_msgs
  message_generation
  sensor_msgs
  std_msgs
)

# The pure library (cw1/) and the ROS adapters (src/cw1_ros/), see setup.py.
catkin_python_setup()

add_service_files(
  FILES
  quat2rodrigues.srv
  quat2zyx.srv
  rotmat2quat.srv
)

generate_messages(DEPENDENCIES geometry_msgs std_msgs)

catkin_package(CATKIN_DEPENDS geometry_msgs message_runtime sensor_msgs std_msgs)

# Node programs and tools (rosrun cw1 ...). catkin writes each one a devel-space wrapper
# that runs it with PYTHON_EXECUTABLE (the Makefile passes /usr/bin/python3), and installs it
# with that interpreter in its first line. The node names carry the coursework's "cw1q..".
#catkin_lint: ignore_once literal_project_name
catkin_install_python(PROGRAMS
  src/cw1q4_node.py
  src/cw1q5b_node.py
  src/cw1q5d_node.py
  src/joint_sliders.py
  src/joint_state_guard.py
  src/readings_5b_node.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

# The user tools. Tools of a source checkout are not executable and not installed: the
# benchmarks and the soak harness (scripts/bench/, `make bench`), the demo and the bag writer
# (demo.py, make_bag.py: `make demo` and `python scripts/make_bag.py` write into the checkout's
# demo/ and data/), the Makefile's helpers (check_deps.py, test_summary.py, make_docs.py) and
# the fresh-Debian check (fresh_debian.sh).
catkin_install_python(PROGRAMS
  scripts/check_submission.py
  scripts/grade_cohort.py
  scripts/urdf_to_dh.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

install(DIRECTORY data launch urdf
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # Every rostest launch file under test/ros/ is one rostest target.
  file(GLOB ROSTEST_FILES RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/ros/*.test)
  list(SORT ROSTEST_FILES)
  foreach(rostest_file ${ROSTEST_FILES})
    add_rostest(${rostest_file})
  endforeach()
endif()

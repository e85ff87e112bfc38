#!/usr/bin/python3
"""joint_sliders: a slider per joint of robot_description, publishing joint_states (sensor_msgs/JointState).

Debian's joint_state_publisher_gui with its PyQt5 crash fixed; parameters, topics and
behaviour: cw1_ros.sliders and joint_state_publisher_gui.
"""
from cw1_ros.sliders import main

if __name__ == "__main__":
    main()

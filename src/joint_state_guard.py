#!/usr/bin/python3
"""joint_state_guard: joint_states -> joint_states_valid without non-finite positions, for robot_state_publisher.

Parameters, topics and behaviour: cw1_ros.guard.
"""
from cw1_ros.guard import main

if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""readings_5b: urdf_joint_states (URDF readings) -> joint_states (readings of the simplified arm, model 5b).

Parameters, topics and behaviour: cw1_ros.readings_5b.
"""
from cw1_ros.readings_5b import main

if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""fkine_5d: tf frames A1..A5 of the youBot arm from joint_states, DH model "5d" (coursework Q5d).

The model derived from the youBot URDF (URDF joint zeros and limits).  Parameters, topics and
behaviour: cw1_ros.fkine.
"""
from cw1_ros.fkine import main

if __name__ == "__main__":
    main("5d")

#!/usr/bin/python3
"""fkine_5b: tf frames A1..A5 of the youBot arm from joint_states, DH model "5b" (coursework Q5b).

The coursework figure's simplified arm.  Parameters, topics and behaviour: cw1_ros.fkine.
"""
from cw1_ros.fkine import main

if __name__ == "__main__":
    main("5b")

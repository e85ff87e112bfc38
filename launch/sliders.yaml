# Parameters of the joint slider window (joint_sliders, joint_state_publisher_gui 1.15) for the
# youBot xacro of this package: URDF readings [rad, m].
rate: 10                  # joint_states messages per second
zeros:                    # where the sliders start: the arm bent forward, frames A1..A5 apart
  arm_joint_1: 2.95       # middle of [0, 5.90]
  arm_joint_2: 0.75       # shoulder tilted forward from the upright 1.35
  arm_joint_3: -1.6       # elbow bent (upright -2.59)
  arm_joint_4: 2.55       # wrist bent (upright 1.79)
  arm_joint_5: 2.92       # middle of [0, 5.85]
  gripper_finger_joint_l: 0.005
  gripper_finger_joint_r: 0.005

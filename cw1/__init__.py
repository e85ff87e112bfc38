"""cw1: rotation representations and forward kinematics of the KUKA youBot arm (pure Python, no ROS)."""

"""cw1_ros: the ROS adapters shared by the cw1 node programs (rospy, tf2)."""

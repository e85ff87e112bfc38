"""Start-up handshake shared by the rostest scripts in this folder.

A ROS 1 connection is counted on the subscriber's side a moment before the
publisher adds it, so a message sent as soon as get_num_connections() says
"connected" can still be dropped — for /joint_states into a node, and again for
the node's /tf out to the test. `handshake` therefore sends probe messages, each
with a fresh stamp, until one of them has come all the way back; only then does
a test start sending the messages it checks.
"""
import rospy


def handshake(send_probe, arrived, timeout=30.0, period=0.25):
    """Send probes until one arrives; return the list of probe stamps sent.

    send_probe(k) publishes probe number k (0, 1, ...) and returns its stamp;
    arrived(stamp) says whether its result has been received. Raises
    AssertionError after `timeout` seconds without an arrival.
    """
    deadline = rospy.get_time() + timeout
    stamps = []
    while not rospy.is_shutdown() and rospy.get_time() < deadline:
        stamps.append(send_probe(len(stamps)))
        wait_until = min(rospy.get_time() + period, deadline)
        while rospy.get_time() < wait_until:
            if arrived(stamps[-1]):
                return stamps
            rospy.sleep(0.01)
    raise AssertionError(f"no probe came back within {timeout} s ({len(stamps)} sent)")

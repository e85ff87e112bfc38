"""URDF joint readings -> readings of the coursework's simplified arm (model 5b), as a topic relay.

The 5b fkine node reads the simplified arm's readings (zero = the arm straight up), the youBot
model and robot_state_publisher the URDF's.  This node subscribes to ``urdf_joint_states``
(sensor_msgs/JointState, URDF readings; relative, so remappable), converts the five arm joints
with :func:`cw1.models.readings_5b` (the mapping the bundled 5b bag was made with: every 5b
frame Ai then has the orientation of the 5d frame Ai) and publishes them on ``joint_states``:

* the arm joints only, by name, in ``cw1.models.JOINT_NAMES`` order, under the message's header
  (stamp unchanged); other joints (the gripper's) are not passed on: the simplified arm has
  none;
* names and positions only: velocities and efforts, which the fkine node does not read, are
  left out;
* a message that cannot be converted is not passed on, with a throttled warning in the words of
  the fkine node (:mod:`cw1_ros.joint_states`): the layout checks, an arm joint missing, a NaN or
  infinite arm position.

Private parameters (read once at start-up; invalid values end the node with a fatal log message
and exit status 1): ``~queue_size`` (int, default 100; subscriber and publisher),
``~warn_period`` (float, seconds, default 5.0).  Both connections use TCP_NODELAY.

:class:`Readings5b` holds the conversion (:meth:`Readings5b.convert` needs no ROS master);
:func:`main` is the node program run by ``src/readings_5b_node.py``.
"""
import math
import threading

import rospy
from sensor_msgs.msg import JointState

from cw1.models import JOINT_NAMES, readings_5b
from cw1_ros.joint_states import (INVALID, JointStateReader, Skip, Warnings, finite_sum,
                                  queue_size_param)
from cw1_ros.node import init_node

__all__ = ["Readings5b", "main"]


class Readings5b:
    """sensor_msgs/JointState of URDF readings -> one of 5b readings (arm joints), or why not.

    warn_period: seconds between two warnings of one kind.  ``convert(msg)`` returns
    ``(out, None)`` (out belongs to this object and is overwritten by the next call) or
    ``(None, Skip)``.  Not thread-safe (``callback`` serialises calls).
    """

    def __init__(self, warn_period=5.0):
        self._reader = JointStateReader(JOINT_NAMES)
        self._warnings = Warnings(warn_period)
        self.warn_period = self._warnings.period
        self._out = JointState()
        self._out.name = list(JOINT_NAMES)
        self._pub = None
        self._lock = threading.Lock()

    def convert(self, msg):
        """The 5b readings of one message of URDF readings (see the module)."""
        q, skip = self._reader.read(msg)
        if skip is not None:
            return None, skip
        if not finite_sum(q):
            bad = ", ".join(f"{name} = {float(v)}" for name, v in zip(JOINT_NAMES, q)
                            if not math.isfinite(v))
            return None, Skip(INVALID, f"non-finite arm position: {bad}")
        q_5b, _ = readings_5b(q)
        out = self._out
        out.header = msg.header
        out.position = q_5b.tolist()
        return out, None

    def callback(self, msg):
        with self._lock:
            out, skip = self.convert(msg)
            if skip is not None:
                self._warnings.warn(skip.kind, f"joint_states message not converted "
                                               f"({skip.kind}): {skip.detail}")
                return
            self._pub.publish(out)

    def attach(self, topic="urdf_joint_states", out_topic="joint_states", queue_size=100):
        """Advertise `out_topic` and subscribe `callback` to `topic`; returns (Subscriber, Publisher)."""
        self._pub = rospy.Publisher(out_topic, JointState, queue_size=queue_size, tcp_nodelay=True)
        sub = rospy.Subscriber(topic, JointState, self.callback, queue_size=queue_size,
                               tcp_nodelay=True)
        return sub, self._pub


def main():
    """Node program: init_node, read the private parameters, subscribe, spin."""
    init_node("readings_5b")
    try:
        queue_size = queue_size_param()
        node = Readings5b(warn_period=rospy.get_param("~warn_period", 5.0))
    except ValueError as exc:
        rospy.logfatal("invalid configuration: %s", exc)
        raise SystemExit(1) from None
    sub, pub = node.attach("urdf_joint_states", "joint_states", queue_size)
    rospy.loginfo("%s (URDF readings) -> %s (readings of the simplified arm, model 5b): joints %s",
                  sub.resolved_name, pub.resolved_name, list(JOINT_NAMES))
    rospy.spin()

"""Joint-state guard: republishes the usable part of each joint state, for robot_state_publisher.

robot_state_publisher (1.15) turns every position it receives into a transform, a NaN or an
infinity included, and puts it on /tf, where every tf2 listener then logs TF_NAN_INPUT or
TF_DENORMALIZED_QUATERNION errors.  This node stands in front of it: it subscribes to
``joint_states`` (sensor_msgs/JointState; relative, so remappable) and publishes on
``joint_states_valid`` (remap robot_state_publisher's ``joint_states`` to it) what can be used:

* a message with no names and no positions, positions without names, names and positions of
  different lengths or a name listed twice is not republished (which joint a position belongs
  to is unknown);
* otherwise the joints with a finite position are republished, by name, in the message's
  order, under the message's header (stamp unchanged, a zero stamp included); a joint whose
  position is NaN or infinite is left out (robot_state_publisher then sends no transform of
  that joint's link for this stamp, as for any joint a message does not carry, and listeners
  keep its earlier ones); a message with no finite position left is not republished;
* the republished message carries names and positions only: velocities and efforts, which
  robot_state_publisher does not read, are left out.

Each kind of problem is warned about at most once per ``~warn_period`` seconds, counting the
events in between, in the words of the fkine node (:mod:`cw1_ros.joint_states`).

Private parameters (read once at start-up; invalid values end the node with a fatal log message
and exit status 1):

``~queue_size`` (int, default 100)
    Subscriber queue length: when the guard falls behind, older messages are dropped (at 1 kHz
    input, at most 0.1 s of backlog).
``~warn_period`` (float, seconds, default 5.0)

Both connections use TCP_NODELAY (a joint state is a small message sent alone).  The publisher
has no queue (rospy's queue_size=None): each message is written to robot_state_publisher's
connection from the callback that made it, which saves the hand-off to a writer thread; should
robot_state_publisher stall, the backlog builds up in the guard's subscriber queue above.

The message logic is :class:`JointStateGuard` (:meth:`JointStateGuard.filter` needs no ROS
master); :func:`main` is the node program run by ``src/joint_state_guard.py``.
"""
import math
import threading
import warnings

import rospy
from sensor_msgs.msg import JointState

from cw1_ros.joint_states import (INVALID, JointStateReader, Skip, Warnings, finite_sum,
                                  queue_size_param)
from cw1_ros.node import init_node

__all__ = ["JointStateGuard", "main"]


class JointStateGuard:
    """sensor_msgs/JointState -> the same message without its unusable joints, or why none is left.

    warn_period: seconds between two warnings of one kind (see ``callback``).
    ``filter(msg)`` returns ``(out, dropped, None)``: out a JointState with msg's header and the
    names and positions of the joints with a finite position (msg's order), dropped the names
    left out (an empty tuple when none); or ``(None, (), Skip)`` when nothing can be republished.
    When no joint is dropped, out carries msg's own name and position lists.  ``out`` belongs to
    this object and is overwritten by the next call.  Not thread-safe (``callback`` serialises).
    """

    def __init__(self, warn_period=5.0):
        self._reader = JointStateReader()     # the layout checks only: every joint is passed on
        self._read = self._reader.read
        self._warnings = Warnings(warn_period)
        self.warn_period = self._warnings.period
        self._out = JointState()
        self._pub = None
        self._lock = threading.Lock()       # rospy runs one callback thread per publisher connection

    def filter(self, msg):
        """The usable part of one JointState (see the class)."""
        positions, skip = self._read(msg)
        if skip is not None:
            return None, (), skip
        out = self._out
        out.header = msg.header
        if finite_sum(positions):
            out.name = msg.name
            out.position = positions
            return out, (), None
        keep = [i for i, v in enumerate(positions) if math.isfinite(v)]
        names = msg.name
        dropped = tuple(names[i] for i, v in enumerate(positions) if not math.isfinite(v))
        detail = ", ".join(f"{names[i]} = {float(positions[i])}" for i in range(len(names))
                           if not math.isfinite(positions[i]))
        if not keep:
            return None, dropped, Skip(INVALID, f"no finite position ({detail})")
        out.name = [names[i] for i in keep]
        out.position = [positions[i] for i in keep]
        return out, dropped, Skip(INVALID, f"left out non-finite {detail}")

    # -- ROS side -------------------------------------------------------------------------------

    def callback(self, msg):
        """Subscriber callback: filter, then publish what is left, with a throttled warning."""
        with self._lock:
            out, _, skip = self.filter(msg)
            if skip is not None:
                if out is None:
                    self._warnings.warn(skip.kind, f"joint_states message not passed on "
                                                   f"({skip.kind}): {skip.detail}")
                else:
                    self._warnings.warn("dropped joints", f"joint_states message passed on "
                                                          f"without some joints ({skip.kind}): "
                                                          f"{skip.detail}")
            if out is not None:
                # publish() serialises at once, so the reused message may change afterwards
                self._pub.publish(out)

    def attach(self, topic="joint_states", out_topic="joint_states_valid", queue_size=100):
        """Advertise `out_topic` and subscribe `callback` to `topic` (queue_size: the subscriber's).

        Returns (Subscriber, Publisher).

        Needs an initialised node.
        """
        # queue_size=None on purpose: publish() writes to the subscriber's socket in the callback
        # thread, without the hand-off to a writer thread (a third of the guard's CPU per message
        # at 1 kHz); rospy warns about any publisher created so, this one is meant.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntaxWarning)
            self._pub = rospy.Publisher(out_topic, JointState, queue_size=None, tcp_nodelay=True)
        sub = rospy.Subscriber(topic, JointState, self.callback, queue_size=queue_size,
                               tcp_nodelay=True)
        return sub, self._pub


def _read_params():
    queue_size = queue_size_param()
    return JointStateGuard(warn_period=rospy.get_param("~warn_period", 5.0)), queue_size


def main():
    """Node program: init_node, read the private parameters, subscribe, spin.

    Invalid parameters end the node with a fatal log message and exit status 1.
    """
    init_node("joint_state_guard")
    try:
        guard, queue_size = _read_params()
    except ValueError as exc:
        rospy.logfatal("invalid configuration: %s", exc)
        raise SystemExit(1) from None
    sub, pub = guard.attach("joint_states", "joint_states_valid", queue_size)
    rospy.loginfo("%s -> %s: joint states with finite positions only", sub.resolved_name,
                  pub.resolved_name)
    rospy.spin()

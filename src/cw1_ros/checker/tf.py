"""The checker's two ends of Q5: the joint states it sends and the tf transforms it records.

:class:`TfRecorder` keeps, per (publishing node, child frame), the latest transform, a short
bounded history, the time its pose last changed, and the first transform for each stamp the
checker sent (a dict, so finding the frames of a joint state costs the same however many
transforms a node floods); poses are composed to the base frame along the parent frames
(:meth:`TfRecorder.lookup`) without a tf2 buffer, so memory stays bounded.  A transform with a
non-finite rotation keeps its translation (the template's ``rotmat2q`` gives NaN rotations at
180 deg; where the frames are still tells which frames they are).
"""
import math
import threading
import time
from collections import deque
from typing import Dict, Optional, Tuple

import numpy as np

__all__ = ["Arrival", "TfRecorder", "Sent", "JointStateSender", "matrix"]

Stamp = Tuple[int, int]


class Arrival:
    """One received transform: sequence number, arrival time (monotonic s), stamp (secs, nsecs),
    parent frame, translation, rotation (x, y, z, w), /tf message number, publishing node."""

    __slots__ = ("seq", "t", "stamp", "parent", "xyz", "quat", "msg", "pub", "static")

    def __init__(self, seq, t, stamp, parent, xyz, quat, msg, pub, static):
        self.seq, self.t, self.stamp, self.parent = seq, t, stamp, parent
        self.xyz, self.quat, self.msg, self.pub, self.static = xyz, quat, msg, pub, static

    @property
    def finite(self) -> bool:
        return all(math.isfinite(v) for v in self.xyz + self.quat)


def matrix(a: Arrival) -> np.ndarray:
    """4x4 pose of an arrival (rotation NaN when its quaternion is not finite or is zero)."""
    T = np.eye(4)
    T[:3, 3] = a.xyz
    x, y, z, w = a.quat
    n = x * x + y * y + z * z + w * w
    if not (math.isfinite(n) and n > 1e-12):
        T[:3, :3] = np.nan
        return T
    s = 2.0 / n
    T[:3, :3] = ((1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)),
                 (s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)),
                 (s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)))
    return T


class TfRecorder:
    """/tf and /tf_static, recorded per publishing node (see the module doc)."""

    DEPTH = 64

    def __init__(self):
        import rospy
        from tf2_msgs.msg import TFMessage
        self.cond = threading.Condition()
        self.seq = 0                # transforms received
        self.msgs = 0               # /tf messages received
        self.watch = set()          # stamps the checker sent
        self.latest = {}            # (pub, child) -> Arrival
        self.history = {}           # (pub, child) -> deque of Arrival
        self.changed = {}           # (pub, child) -> arrival time of the last change of pose
        self.by_stamp = {}          # (pub, child, stamp) -> first Arrival with that watched stamp
        self.any_latest = {}        # child -> latest Arrival from anyone (for parents)
        self.nonfinite = {}         # pub -> [(child, stamp)] of transforms with NaN/inf (bounded)
        self.children = {}          # pub -> set of child frames
        self._subs = [rospy.Subscriber("/tf", TFMessage, self._cb, queue_size=100, tcp_nodelay=True),
                      rospy.Subscriber("/tf_static", TFMessage, self._cb_static, queue_size=100)]

    def close(self):
        for s in self._subs:
            s.unregister()

    def _cb_static(self, msg):
        self._cb(msg, True)

    def _cb(self, msg, static=False):
        pub = msg._connection_header.get("callerid", "?") if hasattr(msg, "_connection_header") else "?"
        now = time.monotonic()
        wake = False
        with self.cond:
            self.msgs += 1
            number = self.msgs
            for t in msg.transforms:
                self.seq += 1
                child = t.child_frame_id.lstrip("/")
                p, r = t.transform.translation, t.transform.rotation
                st = t.header.stamp
                a = Arrival(self.seq, now, (st.secs, st.nsecs), t.header.frame_id.lstrip("/"),
                            (p.x, p.y, p.z), (r.x, r.y, r.z, r.w), number, pub, static)
                key = (pub, child)
                prev = self.latest.get(key)
                if prev is None or prev.xyz != a.xyz or prev.quat != a.quat or prev.parent != a.parent:
                    self.changed[key] = now
                self.latest[key] = a
                hist = self.history.get(key)
                if hist is None:
                    hist = self.history[key] = deque(maxlen=self.DEPTH)
                    self.children.setdefault(pub, set()).add(child)
                hist.append(a)
                self.any_latest[child] = a
                if a.stamp in self.watch and (pub, child, a.stamp) not in self.by_stamp:
                    self.by_stamp[(pub, child, a.stamp)] = a
                    wake = True
                if not a.finite:
                    bad = self.nonfinite.setdefault(pub, [])
                    if len(bad) < 1000:
                        bad.append((child, a.stamp))
            if wake:        # a waiter for a stamp; waiters on a quiet window poll
                self.cond.notify_all()

    # --- queries (call with self.cond held, or accept a racy snapshot) -----------------------
    def frames_of(self) -> Dict[str, set]:
        with self.cond:
            return {pub: set(ch) for pub, ch in self.children.items()}

    def arrival(self, pub: str, child: str, stamp: Optional[Stamp] = None) -> Optional[Arrival]:
        """The first transform of ``child`` from ``pub`` with a watched ``stamp``, or its latest."""
        if stamp is not None:
            return self.by_stamp.get((pub, child, stamp))
        return self.latest.get((pub, child))

    def lookup(self, pub: str, child: str, base: str, stamp: Optional[Stamp] = None, own=()) -> Optional[np.ndarray]:
        """base -> child at ``stamp`` (None: the latest) as a 4x4 array, composed along the parent
        frames: ``own`` frames (the frame set's) from ``pub`` at that stamp, any other parent
        from whoever published it last (a static transform, robot_state_publisher ...).  None
        when a link of the chain is missing or the chain loops."""
        T = np.eye(4)
        frame, hops = child, 0
        while frame != base:
            if frame in own or frame == child:
                a = self.arrival(pub, frame, stamp)
            else:
                a = self.latest.get((pub, frame)) or self.any_latest.get(frame)
            if a is None or hops > 16:
                return None
            T = matrix(a) @ T
            frame, hops = a.parent, hops + 1
        return T


class Sent:
    """A joint state as sent: stamp (secs, nsecs), monotonic send time, the recorder's
    sequence number and /tf message count just before it, names and positions."""

    __slots__ = ("stamp", "t0", "seq0", "msgs0", "names", "positions")

    def __init__(self, stamp, t0, seq0, msgs0, names, positions):
        self.stamp, self.t0, self.seq0, self.msgs0 = stamp, t0, seq0, msgs0
        self.names, self.positions = names, positions


class JointStateSender:
    """Publishes sensor_msgs/JointState with a fresh, strictly increasing wall-clock stamp."""

    def __init__(self, topic: str, recorder: TfRecorder):
        import rospy
        from sensor_msgs.msg import JointState
        self._JointState = JointState
        self._Time = rospy.Time
        self.recorder = recorder
        self.pub = rospy.Publisher(topic, JointState, queue_size=100, tcp_nodelay=True)
        self.topic = self.pub.resolved_name
        self._last = 0
        self.count = 0

    def send(self, names, positions) -> Sent:
        ns = max(time.time_ns(), self._last + 1000)
        self._last = ns
        stamp = (ns // 1000000000, ns % 1000000000)
        msg = self._JointState()
        msg.header.stamp = self._Time(*stamp)
        msg.name = list(names)
        msg.position = [float(v) for v in positions]
        with self.recorder.cond:
            self.recorder.watch.add(stamp)
            seq0, msgs0 = self.recorder.seq, self.recorder.msgs
        t0 = time.monotonic()
        self.pub.publish(msg)
        self.count += 1
        return Sent(stamp, t0, seq0, msgs0, list(names), list(msg.position))

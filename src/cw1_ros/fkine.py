"""Forward-kinematics tf broadcaster of the youBot arm (coursework Q5).

The node subscribes to ``joint_states`` (sensor_msgs/JointState; a relative
name, so remappable), picks the arm joints out by name, computes all DH frames
with one :func:`cw1.dh.fkine_poses` call and broadcasts ``<base_frame> ->
<frame_prefix>1 ... <frame_prefix>n`` (default ``base_link -> A1 ... A5``) in
one ``tf2_ros.TransformBroadcaster.sendTransform`` call per message, stamped
with the message's header stamp.  Every transform goes from the base frame
straight to frame i (the product base . A_1 ... A_i), so a lookup of Ai needs
only that one transform.

The mathematics is in the ``cw1`` library; this module converts messages.
:class:`FkineBroadcaster` holds the message -> transforms logic, which needs
no ROS master (:meth:`FkineBroadcaster.compute`); :func:`main` is the node
program run by ``src/cw1q5b_node.py`` and ``src/cw1q5d_node.py``.

Private parameters (read once at start-up; invalid values end the node with a
fatal log message and exit status 1):

``~model`` (str, default from the entry point: "5b" or "5d")
    Built-in DH model: a key of ``cw1.models.MODELS`` or a model name
    (``cw1.models.get_model``).
``~dh_file`` (str, default "": none)
    Path of a YAML DH model (``cw1.dh.load_model``); overrides ``~model``.
``~joint_names`` (list of str, default: the model's joint names)
    The JointState names of joints 1..n, in chain order.
``~base_frame`` (str, default "base_link")
    Parent frame of every broadcast transform.
``~frame_prefix`` (str, default "A")
    The child frames are ``<frame_prefix>1`` ... ``<frame_prefix>n``.
``~allow_unnamed`` (bool, default false)
    Accept a message without names when it has exactly n positions, taken in
    ``~joint_names`` order.  Otherwise such a message is skipped.
``~queue_size`` (int, default 100)
    Subscriber queue length: when the node falls behind, older messages are
    dropped (at 1 kHz input, at most 0.1 s of backlog).
``~warn_period`` (float, seconds, default 5.0)
    At most one warning per kind of skipped message, and one about stamps
    going backwards, per period; each warning counts the events since the last.

Messages that cannot be used are skipped (no transform is sent) with such a
warning: no names and no positions; positions without names (unless
``~allow_unnamed``); name and position lengths that disagree; a duplicate name
anywhere in the message; an arm joint missing; a NaN or infinite arm joint
position; the same stamp as the previous broadcast (tf2 listeners would drop it
as TF_REPEATED_DATA).  Joints that are not the arm's (the gripper's, for
instance) are ignored, values included.  A zero stamp is replaced by
``rospy.Time.now()`` (simulated time under ``use_sim_time``); if that is zero as
well (no /clock yet) the message is skipped.  Stamps going backwards (a looping
bag) are broadcast as they are, with a warning saying what listeners will do.
"""
import threading

import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import JointState

from cw1.dh import fkine_poses, load_model
from cw1.models import get_model
# The kinds of skipped message (the order of the checks in FkineBroadcaster.compute) and the
# message checks are shared with the other joint-state nodes; re-exported here.
from cw1_ros.joint_states import (DUPLICATE, EMPTY, INVALID, LENGTH, MISSING, NO_TIME, REPEATED,
                                  SKIP_KINDS, UNNAMED, JointStateReader, Skip, Warnings,
                                  check_joint_names, queue_size_param)
from cw1_ros.node import init_node

__all__ = ["Skip", "SKIP_KINDS", "EMPTY", "UNNAMED", "LENGTH", "DUPLICATE", "MISSING", "INVALID",
           "REPEATED", "NO_TIME", "FkineBroadcaster", "main"]

# What tf2 listeners (tf2 0.7) do when the stamps jump back; logged with each jump.
_BACKWARDS_EFFECT = (
    "listeners whose ROS time jumped back too (use_sim_time, bag played with --clock) clear "
    "their buffers and start again from the new stamps; listeners on a steady clock drop the "
    "new transforms while they are more than their cache time (10 s by default) older than "
    "the newest they hold (TF_OLD_DATA) or repeat a stamp they hold (TF_REPEATED_DATA)")


def _check_frame_id(value, what):
    """A tf2 frame id: a non-empty str without a leading '/' or whitespace."""
    if not isinstance(value, str) or not value:
        raise ValueError(f"{what} must be a non-empty string, got {value!r}")
    if value.startswith("/") or any(c.isspace() for c in value):
        raise ValueError(f"{what} must not start with '/' or contain whitespace, got {value!r}")
    return value


class FkineBroadcaster:
    """JointState messages -> the tf transforms base_frame -> frame i of a DH model.

    model: a ``cw1.dh.DHModel`` with n joints.
    joint_names: n distinct JointState names of joints 1..n in chain order
        (default ``model.joint_names``).
    base_frame, frame_prefix: frame ids; the children are prefix + "1" ... prefix + str(n).
    allow_unnamed: accept a message with no names and exactly n positions (joint_names order).
    clock: callable returning the current rospy.Time, used for zero stamps
        (default rospy.Time.now, which needs an initialised node).
    warn_period: seconds between two warnings of one kind (see ``callback``).
    Invalid arguments raise ValueError.

    ``compute(msg)`` is the whole per-message logic and needs no ROS master;
    ``attach`` subscribes ``callback``, which adds the broadcast and the warnings.
    """

    def __init__(self, model, joint_names=None, base_frame="base_link", frame_prefix="A",
                 allow_unnamed=False, clock=None, warn_period=5.0):
        n = len(model.joint_names)
        if joint_names is None:
            joint_names = model.joint_names
        joint_names = check_joint_names(joint_names, n)
        base_frame = _check_frame_id(base_frame, "base_frame")
        if not isinstance(frame_prefix, str):
            raise ValueError(f"frame_prefix must be a string, got {frame_prefix!r}")
        child_frames = tuple(_check_frame_id(f"{frame_prefix}{i}", "frame_prefix + index")
                             for i in range(1, n + 1))
        if base_frame in child_frames:
            raise ValueError(f"base_frame {base_frame!r} is also one of the child frames")
        warnings = Warnings(warn_period)

        self.model = model
        self.joint_names = joint_names
        self.base_frame = base_frame
        self.child_frames = child_frames
        self.allow_unnamed = bool(allow_unnamed)
        self.warn_period = warnings.period
        #: (previous stamp, new stamp) when the last compute() went back in time, else None.
        self.backward_jump = None
        self._clock = rospy.Time.now if clock is None else clock
        self._broadcaster = None
        self._lock = threading.Lock()   # rospy runs one callback thread per publisher connection
        self._reader = JointStateReader(joint_names, allow_unnamed)
        self._read = self._reader.read
        self._last_stamp = None
        self._warnings = warnings
        # One TransformStamped per frame, reused: per message only the stamp and values change.
        self._transforms = []
        for child in child_frames:
            t = TransformStamped()
            t.header.frame_id = base_frame
            t.child_frame_id = child
            self._transforms.append(t)
        self._slots = [(t.header, t.transform.translation, t.transform.rotation)
                       for t in self._transforms]

    # -- the per-message logic (no master needed) ---------------------------------------------

    def compute(self, msg):
        """The transforms for one sensor_msgs/JointState, or why it is skipped.

        Returns ``(transforms, None)``: a list of n geometry_msgs/TransformStamped,
        base_frame -> child_frames[i], all stamped with the message's stamp (the clock's time
        for a zero stamp); or ``(None, Skip(kind, detail))``, kind in SKIP_KINDS.
        The list and its messages belong to this object and are overwritten by the next call
        (copy.deepcopy them to keep them).  ``self.backward_jump`` is set to (previous, new)
        stamps when the stamp is earlier than the previous broadcast's, else None.
        Not thread-safe (``callback`` serialises calls).
        """
        self.backward_jump = None
        q, skip = self._read(msg)     # the layout checks and the arm joints by name
        if skip is not None:
            return None, skip
        stamp = msg.header.stamp
        if stamp.is_zero():
            stamp = self._clock()
            if stamp.is_zero():
                return None, Skip(NO_TIME, "zero stamp and the ROS time is zero (no /clock yet?)")
        last = self._last_stamp
        if last is not None and stamp == last:
            return None, Skip(REPEATED, f"stamp {stamp.to_sec():.9f} s already broadcast "
                                        "(tf2 listeners ignore repeated stamps)")
        try:
            poses = fkine_poses(self.model, q)   # validates q (n finite numbers); one pass
        except ValueError as exc:
            return None, Skip(INVALID, str(exc))
        if last is not None and stamp < last:
            self.backward_jump = (last, stamp)
        self._last_stamp = stamp
        for (header, p, r), (px, py, pz, qx, qy, qz, qw) in zip(self._slots, poses):
            header.stamp = stamp
            p.x, p.y, p.z = px, py, pz
            r.x, r.y, r.z, r.w = qx, qy, qz, qw
        return self._transforms, None

    # -- ROS side -------------------------------------------------------------------------------

    def _warn(self, kind, text):
        """rospy.logwarn for `kind` at most once per warn_period, counting the events in between."""
        self._warnings.warn(kind, text)

    def callback(self, msg):
        """Subscriber callback: compute, then one sendTransform, or a throttled warning."""
        with self._lock:
            transforms, skip = self.compute(msg)
            if skip is not None:
                self._warn(skip.kind, f"joint_states message skipped ({skip.kind}): {skip.detail}")
                return
            if self.backward_jump is not None:
                prev, new = self.backward_jump
                self._warn("backwards", (
                    f"joint_states stamps jumped back {(prev - new).to_sec():.3f} s "
                    f"({prev.to_sec():.3f} -> {new.to_sec():.3f} s, a looping bag?); broadcasting "
                    f"them as they are: {_BACKWARDS_EFFECT}"))
            # publish() serialises at once, so the reused messages may change afterwards.
            self._broadcaster.sendTransform(transforms)

    def attach(self, topic="joint_states", queue_size=100):
        """Create the tf broadcaster and subscribe `callback` to `topic`; returns the Subscriber.

        Needs an initialised node.
        """
        self._broadcaster = tf2_ros.TransformBroadcaster()
        return rospy.Subscriber(topic, JointState, self.callback, queue_size=queue_size,
                                tcp_nodelay=True)


def _read_params(default_model):
    """The node's private parameters -> (FkineBroadcaster, queue_size, model description)."""
    dh_file = rospy.get_param("~dh_file", "")
    if not isinstance(dh_file, str):
        raise ValueError(f"~dh_file must be a path, got {dh_file!r}")
    if dh_file:
        model = load_model(dh_file)
        what = f"DH file {dh_file}"
    else:
        name = rospy.get_param("~model", default_model)
        model = get_model(name)
        what = f"model {name}"
    queue_size = queue_size_param()
    allow_unnamed = rospy.get_param("~allow_unnamed", False)
    if not isinstance(allow_unnamed, bool):
        raise ValueError(f"~allow_unnamed must be true or false, got {allow_unnamed!r}")
    node = FkineBroadcaster(
        model,
        joint_names=rospy.get_param("~joint_names", None),
        base_frame=rospy.get_param("~base_frame", "base_link"),
        frame_prefix=rospy.get_param("~frame_prefix", "A"),
        allow_unnamed=allow_unnamed,
        warn_period=rospy.get_param("~warn_period", 5.0),
        clock=rospy.Time.now)
    return node, queue_size, f"{what} ({model.name}: {model.source})"


def main(default_model):
    """Node program: init_node, read the private parameters, subscribe, spin.

    default_model: the ``~model`` used when that parameter is not set ("5b" or "5d").
    Invalid parameters end the node with a fatal log message and exit status 1.
    """
    init_node(f"fkine_{default_model}")
    try:
        node, queue_size, what = _read_params(default_model)
    except (ValueError, OSError) as exc:
        rospy.logfatal("invalid configuration: %s", exc)
        raise SystemExit(1) from None
    sub = node.attach("joint_states", queue_size)
    rospy.loginfo("%s; joints %s from %s -> tf %s -> %s", what, list(node.joint_names),
                  sub.resolved_name, node.base_frame, ", ".join(node.child_frames))
    rospy.spin()

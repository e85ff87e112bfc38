"""sensor_msgs/JointState checks shared by the cw1 nodes, and their throttled warnings.

:class:`JointStateReader` checks the layout of a message (names and positions of equal
length, no name twice) and picks chosen joints out of it by name; :class:`Warnings` logs a
warning per kind of problem at most once per period, counting the events in between.  The
fkine node (:mod:`cw1_ros.fkine`), the joint-state guard (:mod:`cw1_ros.guard`) and the 5b
readings converter (:mod:`cw1_ros.readings_5b`) all use them, so that one message is judged
alike everywhere and warned about in the same words.

Why a message cannot be used is a :data:`Skip` ``(kind, detail)``: ``kind`` one of
:data:`SKIP_KINDS`, ``detail`` a sentence with plain numbers.  Nothing here needs a ROS master.
"""
import math
import time
from collections import namedtuple
from operator import itemgetter

import rospy

__all__ = ["Skip", "SKIP_KINDS", "EMPTY", "UNNAMED", "LENGTH", "DUPLICATE", "MISSING", "INVALID",
           "REPEATED", "NO_TIME", "check_joint_names", "queue_size_param", "JointStateReader",
           "Warnings", "finite_sum"]

#: Why a message was skipped: ``kind`` is one of SKIP_KINDS, ``detail`` a sentence.
Skip = namedtuple("Skip", "kind detail")

# The kinds of unusable message, in the order the checks run.

EMPTY = "empty"
UNNAMED = "no names"
LENGTH = "length mismatch"
DUPLICATE = "duplicate names"
MISSING = "missing joints"
INVALID = "invalid position"
REPEATED = "repeated stamp"
NO_TIME = "no time"
SKIP_KINDS = (EMPTY, UNNAMED, LENGTH, DUPLICATE, MISSING, INVALID, REPEATED, NO_TIME)

_EMPTY_SKIP = Skip(EMPTY, "no joint names and no positions")


def check_joint_names(joint_names, n=None, what="joint_names"):
    """``joint_names`` as a tuple: distinct non-empty strings (exactly n of them when n is given).

    ValueError naming `what` otherwise.
    """
    if isinstance(joint_names, str) or not isinstance(joint_names, (list, tuple)) \
            or not all(isinstance(s, str) and s for s in joint_names):
        raise ValueError(f"{what} must be a list of non-empty strings, got {joint_names!r}")
    joint_names = tuple(joint_names)
    if n is not None and len(joint_names) != n:
        raise ValueError(f"{what} must name the model's {n} joints, got "
                         f"{len(joint_names)}: {list(joint_names)}")
    if not joint_names:
        raise ValueError(f"{what} must name at least one joint")
    if len(set(joint_names)) != len(joint_names):
        raise ValueError(f"{what} must be distinct, got {list(joint_names)}")
    return joint_names


def queue_size_param(default=100):
    """The private parameter ``~queue_size`` (subscriber queue length): an int >= 1, else ValueError.

    Needs an initialised node.
    """
    queue_size = rospy.get_param("~queue_size", default)
    if isinstance(queue_size, bool) or not isinstance(queue_size, int) or queue_size < 1:
        raise ValueError(f"~queue_size must be an integer >= 1, got {queue_size!r}")
    return queue_size


def finite_sum(values):
    """True when every value of a sequence of floats is finite (an empty one is).

    The fast test a stream of valid messages needs: the sum of finite values is finite unless it
    overflows, so a non-finite sum is checked value by value.
    """
    if math.isfinite(sum(values)):
        return True
    return all(math.isfinite(v) for v in values)


class JointStateReader:
    """The layout checks of sensor_msgs/JointState messages, and the chosen joints by name.

    joint_names: the joints to pick, distinct names (a tuple), or None to check the layout only.
    allow_unnamed: accept a message without names when it has exactly len(joint_names) positions,
        taken in joint_names order (only with joint_names).

    ``read(msg)`` returns ``(values, None)`` or ``(None, Skip)``.  With joint_names, values is
    the tuple of the chosen joints' positions in joint_names order; without, it is
    ``msg.position`` itself (one per name).  The checks, in order: no names and no positions
    (EMPTY); positions without names (UNNAMED, unless allowed; LENGTH when allowed and not
    exactly n); names and positions of different lengths (LENGTH); a name listed twice (DUPLICATE);
    a chosen joint missing (MISSING).  Values are not checked here: the caller decides what a
    non-finite one costs (the whole message, or that joint).  Other joints are ignored.

    A stream repeats one name list, so the name -> index work is done once per new list (the
    last one is cached).  Not thread-safe (one reader per callback lock).
    """

    __slots__ = ("joint_names", "allow_unnamed", "_n", "_names", "_getter", "_names_skip")

    def __init__(self, joint_names=None, allow_unnamed=False):
        self.joint_names = None if joint_names is None else check_joint_names(joint_names)
        self.allow_unnamed = bool(allow_unnamed) and joint_names is not None
        self._n = None if joint_names is None else len(self.joint_names)
        # The last name list seen, and what it gives: a position getter, or why it is unusable.
        self._names = None
        self._getter = None
        self._names_skip = None

    def _index_names(self, names):
        """Cache what a new name list gives: a getter of the chosen positions, or a Skip."""
        self._names = names[:]
        self._getter = None
        self._names_skip = None
        index = {}
        duplicates = set()
        for i, name in enumerate(names):
            if name in index:
                duplicates.add(name)
            index[name] = i
        if duplicates:
            self._names_skip = Skip(DUPLICATE, f"joint names listed more than once: {sorted(duplicates)}")
            return
        if self.joint_names is None:
            self._getter = _identity
            return
        missing = [name for name in self.joint_names if name not in index]
        if missing:
            self._names_skip = Skip(MISSING, f"no position for {missing} (names: {list(names)})")
            return
        idx = [index[name] for name in self.joint_names]
        if len(idx) == 1:       # itemgetter of one index returns the item, not a tuple
            self._getter = lambda positions, i=idx[0]: (positions[i],)
        else:
            self._getter = itemgetter(*idx)

    def read(self, msg):
        """The chosen positions of one JointState (see the class), or why it is unusable."""
        names = msg.name
        positions = msg.position
        if names:
            if len(positions) != len(names):
                return None, Skip(LENGTH, f"{len(names)} names but {len(positions)} positions")
            if names != self._names:
                self._index_names(names)
            if self._getter is None:
                return None, self._names_skip
            return self._getter(positions), None
        if positions:
            if not self.allow_unnamed:
                how = (" (~allow_unnamed takes them in ~joint_names order)"
                       if self.joint_names is not None else "")
                return None, Skip(UNNAMED, f"{len(positions)} positions without joint names{how}")
            if len(positions) != self._n:
                return None, Skip(LENGTH, f"{len(positions)} positions without names, "
                                          f"expected exactly {self._n}")
            return positions, None
        return None, _EMPTY_SKIP


def _identity(positions):
    return positions


class Warnings:
    """Throttled warnings: at most one per kind per period, each counting the events since the last.

    period: seconds (a finite number >= 0; 0 logs every event).  log: called as
    ``log("%s%s", text, more)`` (default rospy.logwarn).  ``warn(kind, text)`` counts one event
    of `kind` and logs it when the kind's last report is `period` or more ago
    (time.monotonic).  Not thread-safe (callers hold their callback lock).
    """

    __slots__ = ("period", "_log", "_last")

    def __init__(self, period=5.0, log=None):
        if isinstance(period, bool) or not isinstance(period, (int, float)) \
                or not math.isfinite(period) or period < 0:
            raise ValueError(f"warn_period must be a finite number of seconds >= 0, got {period!r}")
        self.period = float(period)
        self._log = log
        # kind -> [time of the last report (time.monotonic), events since then]
        self._last = {}

    def warn(self, kind, text):
        """Count one event of `kind`; log `text` if the kind was not reported for a period."""
        now = time.monotonic()
        entry = self._last.get(kind)
        if entry is None:
            entry = self._last[kind] = [-math.inf, 0]
        entry[1] += 1
        if now - entry[0] >= self.period:
            more = f" [{entry[1]} such events since the last report]" if entry[1] > 1 else ""
            entry[0], entry[1] = now, 0
            (self._log or rospy.logwarn)("%s%s", text, more)

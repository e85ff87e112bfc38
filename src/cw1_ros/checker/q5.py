"""Q5: find the submission's frame sets, drive them with joint states and grade their kinematics.

A *frame set* is five frames ``<prefix>1..5`` (or ``<prefix>_1..5``) under the base frame that
one node publishes (:func:`cw1.checking.frame_sets`); which question it answers (5b or 5d) is
told by the ``--frames`` option, else by the node's program file (``cw1q5b_node.py``), else by
the template's frame names, else by where its frames are at the home reading.

The kinematics are graded on joint states in joint_state_publisher's layout (the five arm
joints in URDF order, then the two gripper joints, a fresh stamp each), one reading at a time,
each held until the frames for it have *settled* (:meth:`FrameSet.ready`):

* a set whose frames carry the joint state's stamp is ready when all five frames with that
  stamp have arrived;
* otherwise (``rospy.Time.now()`` stamps, a node that publishes from a timer) when every frame
  has arrived since the reading was sent and none has changed for a quiet window: a few ms for
  a node that publishes on each message, 2.5 periods for one that publishes on its own.

So a callback node, a timer node, a node that stamps with ``Time.now()`` and one that sends each
frame in a message of its own are all graded on their DH table.  The robustness rows come after
(joints by name, stamps, messages per reading, unusable joint states, half-turn frames): advice
with the named cause, FAIL only when the node crashed.
"""
import time
from typing import Dict, List, Optional

import numpy as np

from cw1 import checking as ck

from .common import ignored_node
from .tf import JointStateSender, TfRecorder

__all__ = ["FrameSet", "find_sets", "assign_questions", "wait_frames", "Q5Run"]

#: Readings in a row without frames after which a set is given only a short wait.
MAX_SILENT = 3
#: Quiet window of a set that publishes once per joint state [s].
CALLBACK_QUIET = 0.03
#: Least quiet window of a set that publishes on its own (a timer, a loop) [s].
SPONTANEOUS_QUIET = 0.05
#: A set that publishes on its own and whose frames did not move after a reading: how long
#: before they count as its frames for that reading [s] (at least 3 quiet windows).
SAME_FRAMES_WAIT = 0.5
#: The reading that measures each node's reaction time (within the URDF limits).
LEARN_READING = np.array([0.5, 0.5, -0.5, 0.5, 0.5])
# Nodes whose frames are never a submission's.
_NOT_SUBMISSION = ("robot_state_publisher", "static_transform_publisher", "joint_state_publisher")


class FrameSet:
    """Five frames of one node and everything the check learns about them."""

    def __init__(self, publisher: str, pattern: str, frames):
        self.publisher, self.pattern, self.frames = publisher, pattern, tuple(frames)
        self.question = None        # "5b" or "5d"
        self.how = ""               # how the question was told
        self.program = ""           # the node's program file
        self.carried = False        # the frames carry the joint state's stamp
        self.period = None          # [s] when the node publishes on its own, else None
        self.latency = 0.0          # [s] from a probe to its frames
        self.home = None            # (5, 4, 4) at the home reading (rotations may be NaN)
        self.obs = []               # (label, q, F or None)
        self.sent = []              # the Sent of each reading of obs
        self.msgs = []              # /tf messages that carried one reading's frames
        self.silent = 0
        self.table = None           # the identified DH table for --json (cw1.checking.frames_diagnosis)
        self.arm_frames = None      # its frames at home and the worst reading (cw1.checking.arm_frames)

    @property
    def key(self):
        return "q" + self.question if self.question else None

    @property
    def quiet(self) -> float:
        """How long a non-carried set's frames must stay unchanged to count as settled [s]: a
        node that publishes on its own may still send frames of the previous reading for up to
        its reaction time and a period."""
        if self.period is not None:
            return max(SPONTANEOUS_QUIET, 2.5 * self.period, 3.0 * self.latency)
        return CALLBACK_QUIET

    def answered(self, rec: TfRecorder, sent, before) -> bool:
        """Have all five frames answered ``sent``: with its stamp, or (not carried) changed
        since ``before`` (the latest arrivals when it was sent)?  (rec.cond held.)"""
        for f, b in zip(self.frames, before):
            if self.carried:
                if (self.publisher, f, sent.stamp) not in rec.by_stamp:
                    return False
                continue
            a = rec.latest.get((self.publisher, f))
            if a is None or a.seq <= sent.seq0 or (b is not None and (a.xyz, a.quat) == (b.xyz, b.quat)):
                return False
        return True

    def label(self):
        return "%s %s" % (ck.PART_LABELS["q" + self.question], self.pattern)

    # --- frames of one joint state ---------------------------------------------------------
    def ready(self, rec: TfRecorder, sent, now) -> bool:
        """Have the frames for ``sent`` settled?  (Call with rec.cond held.)"""
        if self.carried:
            return all((self.publisher, f, sent.stamp) in rec.by_stamp for f in self.frames)
        last = 0.0
        for f in self.frames:
            a = rec.latest.get((self.publisher, f))
            if a is None or a.seq <= sent.seq0:
                return False
            last = max(last, rec.changed[(self.publisher, f)])
        if self.period is None:             # frames only in answer to a joint state
            return now - last >= self.quiet
        if last > sent.t0:                  # the frames moved after the reading was sent
            return now - last >= self.quiet
        # nothing moved yet: the node may not have had the reading, or its frames are the same
        return now - sent.t0 >= max(3.0 * self.quiet, SAME_FRAMES_WAIT)

    def poses(self, rec: TfRecorder, base: str, sent) -> Optional[np.ndarray]:
        """(5, 4, 4) base -> frame i for ``sent`` (at its stamp, or the latest), None if missing."""
        out = []
        stamp = sent.stamp if (self.carried and sent is not None) else None
        for f in self.frames:
            T = rec.lookup(self.publisher, f, base, stamp, own=self.frames)
            if T is None:
                return None
            out.append(T)
        return np.array(out)

    def message_count(self, rec: TfRecorder, sent) -> int:
        """How many /tf messages carried the frames of ``sent`` (the settled ones when the
        stamp is not carried).  (rec.cond held.)"""
        if self.carried:
            arrivals = [rec.by_stamp.get((self.publisher, f, sent.stamp)) for f in self.frames]
        else:
            arrivals = [rec.latest.get((self.publisher, f)) for f in self.frames]
        return len({a.msg for a in arrivals if a is not None})


def find_sets(rec: TfRecorder, base: str, known: Dict, programs) -> List[FrameSet]:
    """The frame sets under ``base`` now recorded, new ones created, known ones kept.

    known: {(publisher, pattern): FrameSet}, updated; programs(node) -> the node's program file.
    """
    for pub, children in rec.frames_of().items():
        if pub == "?" or ignored_node(pub):
            continue
        for pattern, frames in ck.frame_sets(children).items():
            key = (pub, pattern)
            if key in known:
                continue
            with rec.cond:
                under = all(rec.lookup(pub, f, base, None, own=frames) is not None for f in frames)
            if not under:
                continue
            program = programs(pub)
            if any(n in program for n in _NOT_SUBMISSION):
                known[key] = None
                continue
            fs = FrameSet(pub, pattern, frames)
            fs.program = program
            known[key] = fs
    return [fs for fs in known.values() if fs is not None]


def assign_questions(sets: List[FrameSet], patterns: Dict[str, str], command_of, wanted, arm, base, rec):
    """Tell each set's question, the first rule that applies: the ``--frames`` pattern (a
    question with a pattern takes no other set), the ``PART=`` of the command that started the
    node, the node's program file (``cw1q5b_node.py``), the template's frame names, where the
    frames are at the home reading, the only set left for the only question left.
    command_of(node) -> the Command that started ``node`` or None; wanted: the Q5 questions
    expected ("5b", "5d")."""
    reserved = set(patterns)

    def take(fs, q, how):
        if q in reserved and patterns[q] != fs.pattern:
            return False
        fs.question, fs.how = q, how
        return True

    for fs in sets:
        if fs.question:
            continue
        cmd = command_of(fs.publisher)
        by_file = ck.part_for_file(fs.program) if fs.program else None
        told = [p[1:] for p in (cmd.parts if cmd is not None and cmd.declared else ()) if p in ("q5b", "q5d")]
        told += [by_file[1:]] if by_file in ("q5b", "q5d") else []
        # a pattern given for both questions: the one the node's command or file tells
        rules = sorted(((q, "the --frames option") for q, pat in patterns.items() if pat == fs.pattern),
                       key=lambda r: r[0] not in told)
        if cmd is not None and cmd.declared:
            rules += [(p[1:], "the command that started its node") for p in cmd.parts if p in ("q5b", "q5d")]
        if by_file in ("q5b", "q5d"):
            rules.append((by_file[1:], "its node's program %s" % fs.program))
        rules += [(q, "the template's frame names") for q, pat in ck.TEMPLATE_FRAMES.items() if pat == fs.pattern]
        for q, how in rules:
            if take(fs, q, how):
                break
        if not fs.question and not rules:
            with rec.cond:
                F = fs.poses(rec, base, None)
            q = ck.question_from_home(F[:, :3, 3], arm) if F is not None else None
            if q:
                take(fs, q, "where its frames are at the home reading")
    free = [fs for fs in sets if not fs.question]
    taken = {fs.question for fs in sets if fs.question}
    left = [q for q in wanted if q not in taken and q not in reserved]
    if len(free) == 1 and len(left) == 1:
        take(free[0], left[0], "the only frame set left for Q%s" % left[0])


def wait_frames(rec: TfRecorder, sets: List[FrameSet], sent, timeout: float) -> Dict[FrameSet, bool]:
    """Wait until every set's frames for ``sent`` have settled (or its wait is over)."""
    done = {}
    deadline = {fs: sent.t0 + (timeout if fs.silent < MAX_SILENT else min(timeout, 0.3)) for fs in sets}
    with rec.cond:
        while True:
            now = time.monotonic()
            for fs in sets:
                if fs not in done and fs.ready(rec, sent, now):
                    done[fs] = True
            pending = [fs for fs in sets if fs not in done and now < deadline[fs]]
            if not pending:
                break
            rec.cond.wait(min(0.005, max(0.0, min(deadline[fs] for fs in pending) - now)))
    return {fs: done.get(fs, False) for fs in sets}


class Q5Run:
    """The joint states of one check and the frame sets they drive."""

    def __init__(self, rec: TfRecorder, sender: JointStateSender, base: str, timeout: float):
        self.rec, self.sender, self.base, self.timeout = rec, sender, base, timeout
        self.probes = []

    def probe(self):
        names, positions = ck.template_joint_state(np.zeros(5))
        self.probes.append(self.sender.send(names, positions))

    def learn(self, sets: List[FrameSet], quiet=0.3):
        """After the probes: which sets carry the stamps and their home frames; then ``quiet`` s
        without joint states tell which sets publish on their own (and how often); then one
        reading tells how long each node takes to answer a joint state (its reaction)."""
        rec = self.rec
        with rec.cond:
            for fs in sets:
                hits = [p for p in self.probes if (fs.publisher, fs.frames[0], p.stamp) in rec.by_stamp]
                fs.carried = bool(hits)
                fs.home = fs.poses(rec, self.base, hits[-1] if hits else None)
            seq0 = rec.seq
        time.sleep(quiet)
        with rec.cond:
            for fs in sets:
                times = [a.t for a in rec.history.get((fs.publisher, fs.frames[0]), ()) if a.seq > seq0]
                if len(times) >= 2:
                    fs.period = max(float(np.median(np.diff(times))), 1e-4)
                elif len(times) == 1:
                    fs.period = quiet
            before = {fs: [rec.latest.get((fs.publisher, f)) for f in fs.frames] for fs in sets}
        names, positions = ck.template_joint_state(LEARN_READING)
        sent = self.sender.send(names, positions)
        deadline = sent.t0 + self.timeout
        pending = set(sets)
        with rec.cond:
            while pending:
                now = time.monotonic()
                for fs in list(pending):
                    if fs.answered(rec, sent, before[fs]):
                        fs.latency = now - sent.t0
                        pending.discard(fs)
                if not pending or now >= deadline:
                    break
                rec.cond.wait(0.005)
        for fs in pending:
            fs.latency = self.timeout

    def send(self, sets: List[FrameSet], q, names=None, positions=None):
        """Send reading q (joint_state_publisher's layout unless names/positions are given) and
        wait for every set's frames: (Sent, {set: (5, 4, 4) frames or None})."""
        if names is None:
            names, positions = ck.template_joint_state(q)
        sent = self.sender.send(names, positions)
        got = wait_frames(self.rec, sets, sent, self.timeout)
        with self.rec.cond:
            frames = {fs: fs.poses(self.rec, self.base, sent) if got[fs] else None for fs in sets}
        for fs in sets:
            fs.silent = 0 if got[fs] else fs.silent + 1
        return sent, frames

    def reading(self, sets: List[FrameSet], label, q):
        """A kinematics reading: sent in joint_state_publisher's layout, its frames recorded in
        every set's observations."""
        sent, frames = self.send(sets, q)
        with self.rec.cond:
            for fs in sets:
                fs.obs.append((label, np.asarray(q, float), frames[fs]))
                fs.sent.append(sent)
                if frames[fs] is not None:
                    fs.msgs.append(fs.message_count(self.rec, sent))
        return sent


def nan_rotations(F) -> List[int]:
    """Frame numbers (1..5) whose rotation is not finite."""
    return [i + 1 for i in range(len(F)) if not np.all(np.isfinite(F[i][:3, :3]))]


def half_turn_words(F_pred, F) -> str:
    """What went wrong with frames F at a half-turn reading ("" when nothing did)."""
    if F is None:
        return "no frames came"
    bad = nan_rotations(F)
    if bad:
        return "frame%s %s came out NaN" % ("s" if len(bad) > 1 else "", ", ".join(map(str, bad)))
    if F_pred is not None:
        pos, ang = ck.frames_error(F_pred, F)
        if ang > ck.ANG_TOL or pos > ck.POS_TOL:
            return "the frames are off by %s rad from what the node's own table gives" % ck.format_numbers([ang], 3)[1:-1]
    return ""

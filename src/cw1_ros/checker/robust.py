"""Q5 robustness rows: what a node does with joint states the template never sends it.

Each row is judged against the node's *own* answers, never against the reference, so that style
is judged apart from kinematics: a wrong table that reads joints by name passes ``joints by
name``.  A row is ADVICE with a named cause when the node misbehaves and FAIL only when its
process died during the row (then with the process's first error).
"""
import time
from typing import Callable, Dict, List

import numpy as np

from cw1 import checking as ck
from cw1.models import JOINT_NAMES

from .q5 import FrameSet, Q5Run, half_turn_words, nan_rotations

__all__ = ["Liveness", "joints_by_name", "stamps", "messages_per_reading", "unusable_joint_states",
           "half_turn_frames"]

ROTMAT2Q_CAUSE = ("the template's rotmat2q takes the angle from arccos of the trace and the axis from the "
                  "skew part: 0/0 at a 180 deg rotation (and NaN when rounding puts the arccos argument just "
                  "past +-1); convert with Shepperd's method instead (start from the largest of w, x, y, z)")
BY_INDEX_CAUSE = ("joints taken by their position in the message (msg.position[:5]), not by name: "
                  "joint_state_publisher happens to send arm_joint_1..5 first, a driver or a bag need not; "
                  "look each joint up by name in msg.name")


class Liveness:
    """Is a set's node still running?  ``alive(fs)`` -> bool; ``why(fs)`` -> its first error."""

    def __init__(self, alive: Callable[[FrameSet], bool], why: Callable[[FrameSet], str]):
        self.alive, self.why = alive, why

    def crashed(self, fs, before) -> str:
        """The crash text when the node was alive ``before`` and is not now ("" otherwise)."""
        if before and not self.alive(fs):
            return self.why(fs) or "the node's process ended"
        return ""


def _row(fs, name, status, summary, cause=""):
    return ck.Check(fs.label(), name, status, summary, diagnosis=cause)


def _crash_row(fs, name, what, crash):
    return _row(fs, name, ck.FAIL, "the node died %s" % what, crash)


def joints_by_name(run: Q5Run, sets: List[FrameSet], seed: int, live: Liveness, picks=3) -> Dict[FrameSet, ck.Check]:
    """Readings already graded, sent again with the joints in another order plus extra joints:
    the frames must be the node's own frames for those readings."""
    idx = [i for i in range(len(sets[0].obs)) if all(fs.obs[i][2] is not None for fs in sets)] or \
        list(range(len(sets[0].obs)))
    chosen = [idx[int(k)] for k in np.unique(np.linspace(0, len(idx) - 1, min(picks, len(idx))).round())] if idx else []
    before = {fs: live.alive(fs) for fs in sets}
    pairs = {fs: [] for fs in sets}
    for k, i in enumerate(chosen):
        label, q, _ = sets[0].obs[i]
        names, positions = ck.shuffled_joint_state(q, k, seed)
        _, frames = run.send(sets, q, names, positions)
        for fs in sets:
            pairs[fs].append((label, fs.obs[i][2], frames[fs], names))
    out = {}
    for fs in sets:
        crash = live.crashed(fs, before[fs])
        if crash:
            out[fs] = _crash_row(fs, "joints by name", "on joint states with the joints in another order", crash)
            continue
        got = [(lb, Fr, F, nm) for lb, Fr, F, nm in pairs[fs] if Fr is not None]
        if not got:
            out[fs] = _row(fs, "joints by name", ck.ADVICE, "could not be judged: no frames for the readings")
            continue
        if any(F is None for _, _, F, _ in got):
            out[fs] = _row(fs, "joints by name", ck.ADVICE,
                           "no frames for a joint state with the joints in another order and extra joints",
                           "the node expects the joint names in one order and no others")
            continue
        errs = [ck.frames_error(Fr, F) for _, Fr, F, _ in got]
        pos = max(e[0] for e in errs)
        ang = max(e[1] for e in errs)
        if pos <= ck.POS_TOL and ang <= ck.ANG_TOL:
            out[fs] = _row(fs, "joints by name", ck.PASS,
                           "%d readings with the joints in another order and extra joints: the same frames" % len(got))
        else:
            out[fs] = _row(fs, "joints by name", ck.ADVICE,
                           "with the joints in another order and extra joints (%s) the frames moved by up to "
                           "%s m and %s rad" % (", ".join(got[0][3]), ck.format_numbers([pos], 3)[1:-1],
                                                ck.format_numbers([ang], 3)[1:-1]), BY_INDEX_CAUSE)
    return out


def stamps(fs: FrameSet) -> ck.Check:
    if fs.carried:
        return _row(fs, "stamps", ck.PASS, "the frames carry the stamp of the joint state they come from")
    return _row(fs, "stamps", ck.ADVICE,
                "no frame carries the stamp of its joint state (the kinematics were graded on the frames that "
                "settled after each reading)",
                "stamped with rospy.Time.now(), not the joint state's header.stamp: with a bag or simulated "
                "time the frames then belong to the wrong moment")


#: A node re-sending its frames more often than this on its own [1/s] is named (a loop
#: without a rate burns a CPU core).
FLOOD_RATE = 200.0


def messages_per_reading(fs: FrameSet) -> ck.Check:
    """One /tf message per reading; a node that re-sends its frames on its own is said to, and
    named when it does so faster than :data:`FLOOD_RATE`."""
    if not fs.msgs:
        return _row(fs, "tf messages per reading", ck.ADVICE, "could not be judged: no frames")
    worst = max(fs.msgs)
    rate = 1.0 / fs.period if fs.period else 0.0
    resent = ("; it re-sends its frames about %s times a second without new joint states" % ck.format_numbers(
        [rate], 2)[1:-1]) if rate else ""
    if worst > 1:
        return _row(fs, "tf messages per reading", ck.ADVICE,
                    "the frames of one reading come in up to %d /tf messages%s" % (worst, resent),
                    "one sendTransform call per frame: one sendTransform([t1, ..., t5]) per joint state sends a "
                    "reading's frames together, so a listener never sees frames of two readings mixed")
    if rate > FLOOD_RATE:
        return _row(fs, "tf messages per reading", ck.ADVICE, "one /tf message per reading" + resent,
                    "a loop that sends without rospy.Rate (or a sleep) burns a CPU core and floods /tf: send "
                    "the frames from the joint-state callback, or at a fixed rate")
    return _row(fs, "tf messages per reading", ck.PASS, "one /tf message per reading (one sendTransform([...]))"
                + resent)


def unusable_joint_states(run: Q5Run, sets: List[FrameSet], good_q, live: Liveness,
                          callback_errors: Callable[[FrameSet], str]) -> Dict[FrameSet, ck.Check]:
    """A joint state without arm_joint_3, one with a NaN, then a good one."""
    rec = run.rec
    names = [n for n in JOINT_NAMES if n != "arm_joint_3"] + list(ck.GRIPPER_JOINTS)
    positions = [0.1, 0.2, 0.3, 0.4] + list(ck.GRIPPER_POSITIONS)
    nan_names, nan_pos = ck.template_joint_state(np.array([0.1, float("nan"), -0.3, 0.4, 0.5]))
    before = {fs: live.alive(fs) for fs in sets}
    with rec.cond:
        bad0 = {fs: len(rec.nonfinite.get(fs.publisher, ())) for fs in sets}
        poses0 = {fs: [rec.latest.get((fs.publisher, f)) for f in fs.frames] for fs in sets}
    s_missing = run.sender.send(names, positions)
    s_nan = run.sender.send(nan_names, nan_pos)
    time.sleep(max([0.3] + [min(fs.quiet + fs.latency, 1.0) for fs in sets]))
    with rec.cond:
        published = {}
        for fs in sets:
            if fs.carried:
                published[fs] = [what for what, s in (("without arm_joint_3", s_missing), ("with a NaN", s_nan))
                                 if any((fs.publisher, f, s.stamp) in rec.by_stamp for f in fs.frames)]
            else:
                now = [rec.latest.get((fs.publisher, f)) for f in fs.frames]
                moved = any(a is not None and b is not None and (a.xyz, a.quat) != (b.xyz, b.quat)
                            for a, b in zip(now, poses0[fs]))
                published[fs] = ["without arm_joint_3 or with a NaN"] if moved else []
        nonfinite = {fs: len(rec.nonfinite.get(fs.publisher, ())) > bad0[fs] for fs in sets}
    _, frames = run.send(sets, good_q)
    out = {}
    for fs in sets:
        crash = live.crashed(fs, before[fs])
        if crash:
            out[fs] = _crash_row(fs, "unusable joint states", "on a joint state without arm_joint_3 or with a NaN",
                                 crash)
            continue
        notes = []
        if published[fs]:
            notes.append("published frames for a joint state %s" % " and for one ".join(published[fs]))
        if nonfinite[fs]:
            notes.append("published non-finite transforms (NaN) for the joint state with a NaN")
        if frames[fs] is None:
            notes.append("published no frames for the good joint state after them")
        if not notes:
            out[fs] = _row(fs, "unusable joint states", ck.PASS,
                           "a joint state without arm_joint_3 and one with a NaN were skipped; the node went on")
            continue
        cause = callback_errors(fs)
        out[fs] = _row(fs, "unusable joint states", ck.ADVICE, "the node " + "; ".join(notes),
                       (cause + "; " if cause else "") + "check that every arm joint is there and finite, and "
                       "skip a joint state that is not with a throttled warning")
    return out


def half_turn_frames(run: Q5Run, sets: List[FrameSet], arm, live: Liveness) -> Dict[FrameSet, ck.Check]:
    """Frames at readings where a frame's rotation is exactly 180 deg
    (:func:`cw1.checking.half_turn_readings`; 5b's home from the probes), against the node's
    own table."""
    out = {}
    for fs in sets:
        fit = ck.fit_chain(fs.obs, polarity_free=(fs.question == "5d"))
        constant = fit is not None and fit.constant(ck.POS_TOL, ck.ANG_TOL)
        before = live.alive(fs)
        found = []
        for label, q in ck.half_turn_readings(fs.question, arm):
            if not np.any(q) and fs.home is not None:
                F = fs.home
            else:
                _, frames = run.send([fs], q)
                F = frames[fs]
            # the node's own frames at q, when its frames are those of one DH chain
            words = half_turn_words(fit.predict(q) if constant else None, F)
            found.append((label, F, words))
        crash = live.crashed(fs, before)
        if crash:
            out[fs] = _crash_row(fs, "half-turn frames", "at a reading with a frame at 180 deg", crash)
            continue
        bad = [(label, F, words) for label, F, words in found if words]
        if not bad:
            out[fs] = _row(fs, "half-turn frames", ck.PASS, "right at %s" % "; at ".join(lb for lb, _, _ in found))
            continue
        label, F, words = bad[0]
        out[fs] = _row(fs, "half-turn frames", ck.ADVICE, "at %s: %s" % (label, words),
                       ROTMAT2Q_CAUSE if (constant or F is None or nan_rotations(F)) else "")
    return out

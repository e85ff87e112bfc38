"""Q5, the tf frames ``base_link -> frame i``: the readings sent, the reference arm, the grading.

Metres, radians; readings ``q`` are what the checker publishes on ``/joint_states``.

* 5b, the simplified arm of the coursework figure driven directly by the readings.  Level (a),
  what any correct DH table of the figure gives: the home stack on the z axis, the distances
  between consecutive origins, all origins in the vertical plane of joint 1 turning with
  joint 1, the angles between the links equal to the readings of joints 2..4 (in magnitude:
  a table may mirror their sense) and frame 5 turning about its z axis with joint 5.  Level (b):
  the frames of this package's 5b model (:data:`cw1.models.YOUBOT_5B`), position and rotation.
* 5d, the real arm, readings = URDF joint positions.  Level (a), valid DH frames: the z axis of
  frame i (i = 1..4) on the line of joint i+1's axis (either direction; any x axes), frame 5's
  origin on ``arm_link_ee`` and its z axis along joint 5's axis.  Level (b), the template's
  stricter wording "frames on the joint positions": the origins of the DH frames derived from the
  URDF by :func:`cw1.urdf_dh.derive` (at the joint origins as far as standard DH allows).
* Level (a) decides pass or fail; level (b) is reported (a difference is advice), because a DH
  table of the same arm can differ in the sign of a twist and the matching theta offset.

:func:`diagnose_frames` names the usual mistakes (joints taken by index, a missing polarity, a
wrong d_i).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, List, Optional, Tuple

import numpy as np

from cw1 import dh, urdf_dh
from cw1.models import JOINT_NAMES, YOUBOT_5B
from .results import ADVICE, FAIL, PASS, Check, Failure, format_numbers

__all__ = [
    "POS_TOL", "ANG_TOL", "HOME_STACK_5B", "LINK_DISTANCES_5B", "GRIPPER_JOINTS",
    "joint_configurations", "joint_state_order",
    "ReferenceArm", "reference_arm", "grade_5b", "grade_5d", "diagnose_frames",
]

#: Q5: positions [m] (3-decimal DH numbers pass, the 2 mm of a wrong d1 does not).
POS_TOL = 5e-4
#: Q5: angles [rad].
ANG_TOL = 2e-3

#: 5b: heights of the frame origins at zero readings [m] (coursework figure).
HOME_STACK_5B = (0.147, 0.302, 0.437, 0.437, 0.655)
#: 5b: distances between consecutive origins 1-2, 2-3, 3-4, 4-5 [m].
LINK_DISTANCES_5B = (0.155, 0.135, 0.0, 0.218)
#: The youBot gripper joints of a real /joint_states (not part of the arm chain).
GRIPPER_JOINTS = ("gripper_finger_joint_l", "gripper_finger_joint_r")

_PI = math.pi


# --------------------------------------------------------------------------------------------
# Q5: joint configurations
# --------------------------------------------------------------------------------------------
def joint_configurations(lower, upper, paths=(), seed: int = 0, n_random: int = 12,
                         path_samples: int = 6) -> List[Tuple[str, np.ndarray]]:
    """Labelled readings of the five arm joints [rad]: home (zeros), the lower and the upper
    limits, each joint alone at its lower and upper limit, ``path_samples`` evenly spaced rows of
    each array in ``paths`` (e.g. the bundled bags' positions, given as (label, (N, 5)) pairs) and
    ``n_random`` seeded uniform readings within the limits (infinite limits: [-pi, pi])."""
    lo = np.where(np.isfinite(lower), lower, -_PI).astype(float)
    hi = np.where(np.isfinite(upper), upper, _PI).astype(float)
    n = lo.shape[0]
    out = [("home", np.zeros(n)), ("lower limits", lo.copy()), ("upper limits", hi.copy())]
    for j in range(n):
        for name, lim in (("lower", lo), ("upper", hi)):
            q = np.zeros(n)
            q[j] = lim[j]
            if q[j] != 0.0:
                out.append(("joint %d at its %s limit" % (j + 1, name), q))
    for label, Q in paths:
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[0] == 0 or Q.shape[1] != n:
            continue
        for k in np.unique(np.linspace(0, Q.shape[0] - 1, path_samples).round().astype(int)):
            out.append(("%s row %d" % (label, k), Q[k].copy()))
    rng = np.random.default_rng(seed)
    for k in range(n_random):
        out.append(("random %d" % k, rng.uniform(lo, hi)))
    return out


def joint_state_order(k: int, seed: int = 0) -> List[str]:
    """The joint names of the k-th joint state the checker sends: the arm joints and the gripper
    joints in a seeded shuffled order that changes with k (a node taking joints by index gets the
    wrong values)."""
    names = list(JOINT_NAMES) + list(GRIPPER_JOINTS)
    rng = np.random.default_rng([seed, k])
    while True:
        perm = [names[i] for i in rng.permutation(len(names))]
        if perm[:5] != list(JOINT_NAMES):
            return perm


# --------------------------------------------------------------------------------------------
# Q5: reference geometry
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ReferenceArm:
    """The youBot arm of the package's URDF: the chain base_link -> arm_link_ee
    (:func:`cw1.urdf_dh.chain_from_urdf`) and the DH frames derived from it
    (:func:`cw1.urdf_dh.derive`)."""

    chain: urdf_dh.UrdfChain
    model: dh.DHModel

    def axes(self, q):
        """Joint axis lines at reading q: (points (5, 3), unit directions (5, 3)) in base_link,
        and the pose of arm_link_ee (4, 4)."""
        L = urdf_dh.urdf_chain_fk(self.chain, q)
        pts = L[:-1, :3, 3]
        dirs = np.array([L[i, :3, :3] @ j.axis for i, j in enumerate(self.chain.joints)])
        return pts, dirs, L[-1]


def reference_arm(urdf_path: str, base: str = "base_link", tip: str = "arm_link_ee") -> ReferenceArm:
    """The reference arm from a URDF or xacro file (the package's urdf/youbot_arm.urdf.xacro)."""
    der = urdf_dh.derive(urdf_path, base, tip, name="youbot_urdf_dh")
    if der.model.joint_names != JOINT_NAMES:
        raise ValueError("the chain %s -> %s has joints %s, expected %s"
                         % (base, tip, list(der.model.joint_names), list(JOINT_NAMES)))
    return ReferenceArm(der.chain, der.model)


def _angle(u, v) -> float:
    nu, nv = np.linalg.norm(u), np.linalg.norm(v)
    if nu < 1e-9 or nv < 1e-9:
        return 0.0
    return float(math.atan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v)))


def _wrap(a: float) -> float:
    return float(urdf_dh.wrap_angle(a))


def _line_gap(o, z, p, u):
    """How far line (o, z) is from line (p, u): (distance [m], angle up to direction [rad],
    displacement vector of o from line (p, u))."""
    z = z / np.linalg.norm(z)
    u = u / np.linalg.norm(u)
    r = o - p
    disp = r - np.dot(r, u) * u
    r2 = p - o
    d2 = np.linalg.norm(r2 - np.dot(r2, z) * z)
    ang = math.atan2(np.linalg.norm(np.cross(z, u)), abs(float(np.dot(z, u))))
    return max(float(np.linalg.norm(disp)), float(d2)), ang, disp


class _Worst:
    """Worst error of one quantity over the readings, with the reading where it occurs."""

    def __init__(self, what, tol, unit):
        self.what, self.tol, self.unit = what, tol, unit
        self.value, self.where, self.count, self.bad = 0.0, "", 0, 0

    def add(self, err, where):
        self.count += 1
        err = float(err) if math.isfinite(err) else math.inf
        if err > self.tol:
            self.bad += 1
        if err > self.value or not self.where:
            self.value, self.where = err, where

    @property
    def ok(self):
        return self.bad == 0

    def line(self):
        return "%s: worst %.3g %s at %s%s" % (self.what, self.value, self.unit, self.where,
                                             "" if self.ok else " (%d of %d readings off)" % (self.bad, self.count))


def _violations(bad, total, shown=3):
    """'2 of 11 properties violated: A (worst 0.01 m); B (worst 0.3 rad)' (at most ``shown``)."""
    parts = ["%s (worst %.3g %s)" % (w.what, w.value, w.unit) for w in bad[:shown]]
    more = "; and %d more" % (len(bad) - shown) if len(bad) > shown else ""
    return "%d of %d properties violated: %s%s" % (len(bad), total, "; ".join(parts), more)


def _reading_text(label, q):
    return "%s q = %s" % (label, format_numbers(q, 4))


def grade_5b(part: str, observations, frames_label: str = "") -> List[Check]:
    """Checks of 5b frames.

    observations: (label, q (5,), frames) triples, frames a (5, 4, 4) array of base_link ->
    frame i poses at reading q, or None when no frame came for that reading.  Returns the level
    (a) check (FAIL on any violation) and the level (b) check (ADVICE when the frames differ from
    this package's 5b model).
    """
    obs = [(lb, np.asarray(q, float), F) for lb, q, F in observations if F is not None]
    if not obs:
        return [Check(part, "5b geometry (a)", FAIL, "no frames to check"),
                Check(part, "5b model (b)", ADVICE, "no frames to check")]
    stack = _Worst("home stack on the z axis at %s m" % format_numbers(HOME_STACK_5B, 4), POS_TOL, "m")
    dists = [_Worst("|o%d o%d| = %.3f m" % (i + 1, i + 2, d), POS_TOL, "m") for i, d in enumerate(LINK_DISTANCES_5B)]
    plane = _Worst("origins in the vertical plane of joint 1", POS_TOL, "m")
    turn1 = _Worst("the plane turns with joint 1", ANG_TOL, "rad")
    bends = [_Worst("angle at joint %d = |q%d|" % (j, j), ANG_TOL, "rad") for j in (2, 3, 4)]
    roll5 = _Worst("frame 5 turns about its z axis with joint 5", ANG_TOL, "rad")
    home = [o for o in obs if not np.any(o[1])]
    ref_home_rel = None
    if home:
        F = home[0][2]
        err = max(float(np.linalg.norm(F[i][:3, 3] - (0.0, 0.0, HOME_STACK_5B[i]))) for i in range(5))
        stack.add(err, _reading_text(home[0][0], home[0][1]))
        R = F[3][:3, :3].T @ F[4][:3, :3]
        ref_home_rel = math.atan2(R[1, 0], R[0, 0])
    plane_offset = None
    for lb, q, F in obs:
        where = _reading_text(lb, q)
        o = np.array([F[i][:3, 3] for i in range(5)])
        for i, w in enumerate(dists):
            w.add(abs(np.linalg.norm(o[i + 1] - o[i]) - LINK_DISTANCES_5B[i]), where)
        h = o[:, :2]
        k = int(np.argmax(np.linalg.norm(h, axis=1)))
        if np.linalg.norm(h[k]) > 10 * POS_TOL:
            u = h[k] / np.linalg.norm(h[k])
            plane.add(float(np.max(np.abs(h[:, 0] * u[1] - h[:, 1] * u[0]))), where)
            az = math.atan2(u[1], u[0]) - q[0]
            if plane_offset is None:
                plane_offset = az
            d = _wrap(az - plane_offset)
            turn1.add(min(abs(d), abs(_wrap(d + _PI))), where)
        else:
            plane.add(0.0, where)
        segs = [o[1] - o[0], o[2] - o[1], o[4] - o[3]]
        bends[0].add(abs(_angle((0.0, 0.0, 1.0), segs[0]) - abs(_wrap(q[1]))), where)
        bends[1].add(abs(_angle(segs[0], segs[1]) - abs(_wrap(q[2]))), where)
        bends[2].add(abs(_angle(segs[1], segs[2]) - abs(_wrap(q[3]))), where)
        if ref_home_rel is not None:
            R = F[3][:3, :3].T @ F[4][:3, :3]
            rel = _wrap(math.atan2(R[1, 0], R[0, 0]) - ref_home_rel)
            tilt = _angle(F[3][:3, 2], F[4][:3, 2])
            roll5.add(max(abs(abs(rel) - abs(_wrap(q[4]))), tilt), where)
    worsts = [stack] + dists + [plane, turn1] + bends + [roll5]
    if not home:
        worsts.remove(stack)
        worsts.remove(roll5)
    bad = [w for w in worsts if not w.ok]
    a_status = PASS if not bad else FAIL
    a_summary = ("%d readings: the geometry of the coursework figure holds" % len(obs) if not bad
                 else _violations(bad, len(worsts)))
    checks = [Check(part, "5b geometry (a)", a_status, a_summary,
                    [Failure(w.what, w.where, "%.4g %s" % (w.value, w.unit), "<= %g %s" % (w.tol, w.unit),
                             "%d of %d readings" % (w.bad, w.count)) for w in bad],
                    details=[w.line() for w in worsts], cases=len(obs))]
    # level (b)
    pos = [_Worst("frame %d position" % (i + 1), POS_TOL, "m") for i in range(5)]
    rot = [_Worst("frame %d rotation" % (i + 1), ANG_TOL, "rad") for i in range(5)]
    for lb, q, F in obs:
        where = _reading_text(lb, q)
        ref = dh.fkine(YOUBOT_5B, q)
        for i in range(5):
            pos[i].add(float(np.linalg.norm(F[i][:3, 3] - ref[i][:3, 3])), where)
            rot[i].add(_rotation_angle(ref[i][:3, :3].T @ F[i][:3, :3]), where)
    worsts_b = [w for pair in zip(pos, rot) for w in pair]
    bad_b = [w for w in worsts_b if not w.ok]
    checks.append(Check(
        part, "5b model (b)", PASS if not bad_b else ADVICE,
        "frames equal this package's 5b model" if not bad_b else
        "frames differ from this package's 5b model (%s); a table with other twist signs can "
        "still be right, see level (a)" % ", ".join(w.what for w in bad_b),
        [Failure(w.what, w.where, "%.4g %s" % (w.value, w.unit), "<= %g %s" % (w.tol, w.unit),
                 "%d of %d readings" % (w.bad, w.count)) for w in bad_b],
        details=[w.line() for w in worsts_b], cases=len(obs)))
    return checks


def _rotation_angle(R) -> float:
    c = max(-1.0, min(1.0, 0.5 * (float(np.trace(R)) - 1.0)))
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return float(math.atan2(0.5 * np.linalg.norm(v), c))


def _errors_5d(arm: ReferenceArm, q, F, home=None):
    """Level (a) errors of 5d frames F at reading q: per frame (position error [m], angle [rad],
    displacement vector), then, when the home frames are given, per frame the change since home of
    the frame's pose in its link (arm_link_i; frame 5 in arm_link_ee): (position [m], angle [rad])."""
    pts, dirs, ee = arm.axes(q)
    out = []
    for i in range(4):
        d, a, disp = _line_gap(F[i][:3, 3], F[i][:3, 2], pts[i + 1], dirs[i + 1])
        out.append((d, a, disp))
    disp = F[4][:3, 3] - ee[:3, 3]
    ang = math.atan2(np.linalg.norm(np.cross(F[4][:3, 2], dirs[4])), abs(float(np.dot(F[4][:3, 2], dirs[4]))))
    out.append((float(np.linalg.norm(disp)), ang, disp))
    attached = []
    if home is not None:
        q0, F0 = home
        L = urdf_dh.urdf_chain_fk(arm.chain, q)
        L0 = urdf_dh.urdf_chain_fk(arm.chain, q0)
        for i in range(5):
            k = 5 if i == 4 else i
            rel = np.linalg.inv(L[k]) @ F[i]
            rel0 = np.linalg.inv(L0[k]) @ F0[i]
            attached.append((float(np.linalg.norm(rel[:3, 3] - rel0[:3, 3])),
                             _rotation_angle(rel0[:3, :3].T @ rel[:3, :3])))
    return out, attached


def grade_5d(part: str, arm: ReferenceArm, observations) -> List[Check]:
    """Checks of 5d frames (see :func:`grade_5b` for ``observations``): level (a) valid DH frames
    of the URDF arm (FAIL on violation), level (b) origins on those of the DH frames derived from
    the URDF (ADVICE when off).

    Level (a): frame i's z axis on the line of joint i+1's axis (i = 1..4, either direction),
    frame 5's origin on arm_link_ee with its z axis along joint 5's axis, and, when the home
    reading is among the observations, every frame fixed in its link (arm_link_i, frame 5 in
    arm_link_ee): its pose in the link is the same at every reading as at home (this is what a
    reading with the wrong sense or offset breaks, whatever x axes the table chose).
    """
    obs = [(lb, np.asarray(q, float), F) for lb, q, F in observations if F is not None]
    if not obs:
        return [Check(part, "5d DH frames (a)", FAIL, "no frames to check"),
                Check(part, "5d joint positions (b)", ADVICE, "no frames to check")]
    names = arm.chain.joint_names
    pos = [_Worst("frame %d z axis on the axis line of %s" % (i + 1, names[i + 1]), POS_TOL, "m") for i in range(4)]
    pos.append(_Worst("frame 5 origin on arm_link_ee", POS_TOL, "m"))
    ang = [_Worst("frame %d z axis along %s" % (i + 1, names[min(i + 1, 4)]), ANG_TOL, "rad") for i in range(5)]
    home = [(q, F) for lb, q, F in obs if not np.any(q)]
    home = home[0] if home else None
    fix_p = [_Worst("frame %d fixed in %s (position)" % (i + 1, "arm_link_ee" if i == 4 else "arm_link_%d" % (i + 1)),
                    POS_TOL, "m") for i in range(5)]
    fix_r = [_Worst("frame %d fixed in %s (rotation)" % (i + 1, "arm_link_ee" if i == 4 else "arm_link_%d" % (i + 1)),
                    ANG_TOL, "rad") for i in range(5)]
    for lb, q, F in obs:
        where = _reading_text(lb, q)
        lines, attached = _errors_5d(arm, q, F, home)
        for i, (d, a, _) in enumerate(lines):
            pos[i].add(d, where)
            ang[i].add(a, where)
        for i, (d, a) in enumerate(attached):
            fix_p[i].add(d, where)
            fix_r[i].add(a, where)
    worsts = [w for pair in zip(pos, ang) for w in pair]
    if home is not None:
        worsts += [w for pair in zip(fix_p, fix_r) for w in pair]
    bad = [w for w in worsts if not w.ok]
    checks = [Check(part, "5d DH frames (a)", PASS if not bad else FAIL,
                    "%d readings: valid DH frames of the URDF arm" % len(obs) if not bad else
                    _violations(bad, len(worsts)),
                    [Failure(w.what, w.where, "%.4g %s" % (w.value, w.unit), "<= %g %s" % (w.tol, w.unit),
                             "%d of %d readings" % (w.bad, w.count)) for w in bad],
                    details=[w.line() for w in worsts], cases=len(obs))]
    onj = [_Worst("frame %d origin" % (i + 1), POS_TOL, "m") for i in range(5)]
    for lb, q, F in obs:
        where = _reading_text(lb, q)
        ref = dh.fkine(arm.model, q)
        base = np.asarray(arm.model.base)
        for i in range(5):
            onj[i].add(float(np.linalg.norm(F[i][:3, 3] - (base @ ref[i])[:3, 3])), where)
    bad_b = [w for w in onj if not w.ok]
    checks.append(Check(
        part, "5d joint positions (b)", PASS if not bad_b else ADVICE,
        "frames on the joint positions (origins of the DH frames derived from the URDF)" if not bad_b else
        "origins off the joint positions: %s" % ", ".join(w.what for w in bad_b),
        [Failure(w.what, w.where, "%.4g %s" % (w.value, w.unit), "<= %g %s" % (w.tol, w.unit),
                 "%d of %d readings" % (w.bad, w.count)) for w in bad_b],
        details=[w.line() for w in onj], cases=len(obs)))
    return checks


# --------------------------------------------------------------------------------------------
# Q5: naming the mistake
# --------------------------------------------------------------------------------------------
def _level_a_error(kind, arm, q, F, home=None):
    if kind == "5b":
        ref = dh.fkine(YOUBOT_5B, q)
        # position only: level (a) accepts mirrored tables, whose positions differ from the
        # model's; the hypotheses below are tested against the model, the usual table.
        return max(float(np.linalg.norm(F[i][:3, 3] - ref[i][:3, 3])) for i in range(5))
    lines, attached = _errors_5d(arm, q, F, home)
    return max([max(d, 0.3 * a) for d, a, _ in lines] + [max(d, 0.3 * a) for d, a in attached])


def diagnose_frames(kind: str, observations, arm: Optional[ReferenceArm] = None) -> List[str]:
    """Sentences naming the mistakes that wrong frames match.

    kind: "5b" or "5d".  observations: 4-tuples (label, q (5,), frames (5, 4, 4) or None, sent),
    ``sent`` = (names, positions) of the JointState message as it was sent.
    Hypotheses, the first that explains the frames wins: joints taken by index (the first five
    positions of the message), readings treated as degrees, the sense of joints 1 and 5, or of
    one joint, turned the other way (5d: in the URDF joints 1 and 5 turn about -z).  For 5d the
    d of frames 1 and 5 are compared with the URDF at the home reading (the height of joint 2's
    axis; the distance from DH frame 4 to arm_link_ee).
    """
    obs = [(lb, np.asarray(q, float), F, sent) for lb, q, F, sent in observations if F is not None]
    if not obs:
        return []
    home_obs = [o for o in obs if not np.any(o[1])]
    home = (home_obs[0][1], home_obs[0][2]) if home_obs else None
    base_err = max(_level_a_error(kind, arm, q, F, home) for _, q, F, _ in obs)
    if base_err <= POS_TOL:
        return []
    home_err = _level_a_error(kind, arm, home[0], home[1], home) if home else 0.0
    floor = max(POS_TOL, 1.5 * home_err)
    hypotheses: List[Tuple[str, Callable]] = []

    def by_index(q, sent):
        names, positions = sent
        return np.asarray(positions[:5], dtype=float)

    hypotheses.append(("joints taken by position index, not by name (the message also carries the "
                       "gripper joints, in any order)", by_index))
    hypotheses.append(("joint readings treated as degrees (converted with radians())",
                       lambda q, sent: np.radians(q)))
    for js in ((0, 4), (0,), (4,), (1,), (2,), (3,)):
        def negate(q, sent, js=js):
            q = q.copy()
            q[list(js)] *= -1.0
            return q
        words = " and ".join("arm_joint_%d" % (j + 1) for j in js)
        hypotheses.append(("polarity: the frames follow %s turned the other way%s" % (
            words, " (in the URDF joints 1 and 5 turn about -z)" if kind == "5d" else ""), negate))
    found = []
    for text, fn in hypotheses:
        try:
            err = max(_level_a_error(kind, arm, fn(q, sent), F, home) for _, q, F, sent in obs)
        except (ValueError, IndexError):
            continue
        if err <= floor and err < 0.5 * base_err:
            found.append(text)
            break
    if kind == "5d" and home is not None and home_err > POS_TOL:
        q, F = home
        pts, dirs, ee = arm.axes(q)
        h1, h2 = float(F[0][2, 3]), float(pts[1][2])
        if abs(h1 - h2) > POS_TOL:
            found.append("d1: frame 1 is %.4f m above base_link; the axis of arm_joint_2 is %.4f m "
                         "above it" % (h1, h2))
        z4 = F[3][:3, 2] / np.linalg.norm(F[3][:3, 2])
        d5 = float(np.dot(F[4][:3, 3] - F[3][:3, 3], z4))
        d5_true = float(arm.model.d[4])
        if abs(abs(d5) - d5_true) > POS_TOL:
            found.append("d5: frame 5 is %.4f m from frame 4 along z4; arm_link_ee is %.4f m from "
                         "the DH frame 4 origin along joint 5's axis" % (abs(d5), d5_true))
    return found

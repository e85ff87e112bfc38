"""Q5, the tf frames ``base_link -> frame i``: the readings sent, the reference arm, the grading.

Metres, radians; readings ``q`` are the positions of arm_joint_1..5 the checker publishes on
``/joint_states``; frames ``F`` are (5, 4, 4) poses base_link -> frame i (i = 1..5).

Joint states.  The kinematics readings go out in ``joint_state_publisher``'s layout
(:func:`template_joint_state`: the five arm joints, then the two gripper joints, always in that
order), so a node that takes its joints by index is graded on its DH table; the robustness rows
use shuffled names with extra joints (:func:`shuffled_joint_state`).  No kinematics reading puts a
frame of the 5b model or of the 5d reference within 1e-6 rad of 0 or 180 deg
(:func:`kinematics_readings`, :func:`near_half_turn`: the template's ``rotmat2q`` takes the
angle from arccos of the trace and the axis from the skew part, 0/0 there); one robustness row
asks for such a frame on purpose (:func:`half_turn_reading`).

The chain of a node's frames (:func:`fit_chain`): ``C_j = Rz(-p_j q_j) F_{j-1}^-1 F_j`` (F_0 = I)
is the same at every reading for every standard-DH table driven by ``theta_j = p_j q_j + const``;
from the C_j the frames the node's own table gives at any reading are predicted
(:meth:`ChainFit.predict`).

* 5b, the simplified arm of the coursework figure driven directly by the readings.  Level (a)
  (pass or fail), what every valid DH table of the figure gives (either twist sign with its theta
  offset, alpha = pi variants, a constant theta_1 offset): the chain property with p_j = +1 for
  j = 1..5 (a negated joint, degrees, frames without rotation break it), the home stack on the
  base z axis at 0.147, 0.302, 0.437, 0.437, 0.655 m (from the home probe, else predicted by the
  chain), the distances between consecutive origins, all origins in the vertical plane of joint 1
  turning with joint 1, the bend angles |q2|, |q3|, |q4| between the links, frame 5's z parallel
  to frame 4's.  Level (b) (advice): the frames of this package's 5b model
  (:data:`cw1.models.YOUBOT_5B`); a constant turn of the whole arm about base z is named as a
  theta_1 offset.
* 5d, the real arm, readings = URDF joint positions.  Level (a), valid DH frames of the URDF
  arm: the z axis of frame i (i = 1..4) on the line of joint i+1's axis (either direction; any x
  axes), frame 5's origin anywhere on joint 5's axis line with its z along it (d5 = 0.130 at
  ``arm_link_5`` is as valid as 0.185 at ``arm_link_ee``), and every frame fixed in its link
  (frame i in ``arm_link_i``, frame 5 in ``arm_link_5``): its pose there the same at every
  reading, compared with the home probe or else the first reading with frames (this is what a
  joint's sense or a constant offset breaks, whatever x axes the table chose).  Level (b)
  (advice), the template's stricter wording "frames on the joint positions": the origins of the
  DH frames :func:`cw1.urdf_dh.derive` places (frame 5 at ``arm_link_ee``), and where frame 5 is
  relative to ``arm_link_ee``.

:func:`diagnose_frames` names a mistake only when it explains the frames: readings as degrees,
one joint (or joints 1 and 5) turned the other way, frames without rotation, a wrong d1 or d5,
and (5b, level (b)) a theta_1 offset.  :func:`frame_sets`, :func:`question_from_home` and
:func:`part_for_file` find the frames and tell 5b from 5d.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from cw1 import dh, urdf_dh
from cw1.models import JOINT_NAMES, YOUBOT_5B, YOUBOT_5D
from .diagnose import Diagnosis, diagnose_table, table_json
from .tolerances import ANG_TOL, POS_TOL
from .identify import Table, _project_rotation, _rotation_angles, _wrap, identify_table
from .results import ADVICE, FAIL, PASS, Check, Failure, format_numbers

__all__ = [
    "HALF_TURN_TOL", "HOME_STACK_5B", "LINK_DISTANCES_5B", "GRIPPER_JOINTS",
    "GRIPPER_POSITIONS", "EXTRA_JOINTS", "TEMPLATE_FRAMES",
    "template_joint_state", "shuffled_joint_state", "joint_state_order",
    "joint_configurations", "near_half_turn", "kinematics_readings", "half_turn_reading", "half_turn_readings",
    "ChainFit", "fit_chain", "frames_error",
    "ReferenceArm", "reference_arm", "grade_5b", "grade_5d", "level_a_failed", "frames_table", "frames_diagnosis",
    "diagnose_frames",
    "frame_sets", "question_from_home", "part_for_file",
]

#: Kinematics readings keep every frame rotation farther than this from 0 and pi [rad].
HALF_TURN_TOL = 1e-6

#: 5b: heights of the frame origins at zero readings [m] (coursework figure).
HOME_STACK_5B = (0.147, 0.302, 0.437, 0.437, 0.655)
#: 5b: distances between consecutive origins 1-2, 2-3, 3-4, 4-5 [m].
LINK_DISTANCES_5B = (0.155, 0.135, 0.0, 0.218)
#: The youBot gripper joints of a real /joint_states (not part of the arm chain).
GRIPPER_JOINTS = ("gripper_finger_joint_l", "gripper_finger_joint_r")
#: Their positions in every joint state the checker sends [m].
GRIPPER_POSITIONS = (0.0113, 0.0071)
#: Joints of other parts of a youBot (name, position) added to the shuffled joint states.
EXTRA_JOINTS = (("base_joint", 0.7), ("wheel_joint_fl", -1.3), ("wheel_joint_br", 2.1))
#: The template's frame names of each question (``{i}`` = 1..5).
TEMPLATE_FRAMES = {"5b": "arm5b_link_{i}", "5d": "arm5d_link_{i}"}

_PI = math.pi
_EYE4 = np.eye(4)


# --------------------------------------------------------------------------------------------
# Q5: joint states
# --------------------------------------------------------------------------------------------
def _five(q, what="q") -> List[float]:
    try:
        values = [float(v) for v in q]
    except (TypeError, ValueError):
        raise ValueError("%s: expected 5 joint positions [rad], got %r" % (what, q)) from None
    if len(values) != len(JOINT_NAMES):
        raise ValueError("%s: expected 5 joint positions [rad], got %d" % (what, len(values)))
    return values


def template_joint_state(q) -> Tuple[List[str], List[float]]:
    """(names, positions) of a JointState in joint_state_publisher's layout: arm_joint_1..5 then
    the two gripper joints, always in that order; positions q [rad] then GRIPPER_POSITIONS [m]."""
    return list(JOINT_NAMES) + list(GRIPPER_JOINTS), _five(q) + list(GRIPPER_POSITIONS)


def shuffled_joint_state(q, k: int, seed: int = 0) -> Tuple[List[str], List[float]]:
    """(names, positions) of the k-th shuffled JointState: the arm and gripper joints of
    :func:`template_joint_state` plus EXTRA_JOINTS (positions != 0), in an order drawn from
    (seed, k) that never starts with the five arm joints in order (a node taking joints by index
    gets other values).  Deterministic; k, seed >= 0."""
    if k < 0 or seed < 0:
        raise ValueError("k and seed must be >= 0, got k = %r, seed = %r" % (k, seed))
    names, positions = template_joint_state(q)
    names += [n for n, _ in EXTRA_JOINTS]
    positions += [float(p) for _, p in EXTRA_JOINTS]
    rng = np.random.default_rng([int(seed), int(k)])
    while True:
        perm = rng.permutation(len(names)).tolist()
        order = [names[i] for i in perm]
        if order[:5] != list(JOINT_NAMES):
            return order, [positions[i] for i in perm]


def joint_state_order(k: int, seed: int = 0) -> List[str]:
    """The joint names (arm and gripper joints only) of the k-th shuffled joint state of the
    single-module checker: a seeded order that changes with k and never starts with the five arm
    joints in order."""
    names = list(JOINT_NAMES) + list(GRIPPER_JOINTS)
    rng = np.random.default_rng([seed, k])
    while True:
        perm = [names[i] for i in rng.permutation(len(names))]
        if perm[:5] != list(JOINT_NAMES):
            return perm


# --------------------------------------------------------------------------------------------
# Q5: rotations of frames
# --------------------------------------------------------------------------------------------
def _angles(F) -> np.ndarray:
    """Rotation angles [rad] in [0, pi] of the rotation parts of F (..., 4, 4) (or (..., 3, 3)):
    atan2(|skew| / 2, (trace - 1) / 2), accurate at 0 and at pi."""
    return _rotation_angles(np.asarray(F, dtype=float)[..., :3, :3])


def _rotation_angle(R) -> float:
    a = float(_angles(np.asarray(R, dtype=float)))
    return a if math.isfinite(a) else math.inf


def near_half_turn(F, tol: float = HALF_TURN_TOL) -> bool:
    """True when the rotation of some frame of F ((n, 4, 4) poses, or one (4, 4)) is within
    ``tol`` rad of 0 or of pi: where an angle from arccos of the trace and an axis from the skew
    part (the template's ``rotmat2q``) give 0/0 or NaN.  Non-finite frames count as False."""
    a = np.atleast_1d(_angles(F))
    ok = np.isfinite(a)
    with np.errstate(invalid="ignore"):     # NaN angles compare False (numpy 1.17 warns)
        return bool(np.any(ok & ((a <= tol) | (a >= _PI - tol))))


# --------------------------------------------------------------------------------------------
# Q5: readings
# --------------------------------------------------------------------------------------------
def _limits(lower, upper):
    lo = np.where(np.isfinite(lower), lower, -_PI).astype(float)
    hi = np.where(np.isfinite(upper), upper, _PI).astype(float)
    return lo, hi


def joint_configurations(lower, upper, paths=(), seed: int = 0, n_random: int = 12,
                         path_samples: int = 6) -> List[Tuple[str, np.ndarray]]:
    """Labelled readings of the five arm joints [rad]: home (zeros), the lower and the upper
    limits, each joint alone at its lower and upper limit, ``path_samples`` evenly spaced rows of
    each array in ``paths`` (e.g. the bundled bags' positions, given as (label, (N, 5)) pairs) and
    ``n_random`` seeded uniform readings within the limits (infinite limits: [-pi, pi])."""
    lo, hi = _limits(lower, upper)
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


def _reference_models(arm) -> List[dh.DHModel]:
    return [YOUBOT_5B, arm.model if arm is not None else YOUBOT_5D]


def _avoids_half_turns(q, models, tol=HALF_TURN_TOL) -> bool:
    return not any(near_half_turn(dh.fkine(m, q), tol) for m in models)


#: Steps [rad] by which an excluded reading is moved inside the limits, tried in this order.
_NUDGES = (0.02, 0.05, 0.1, 0.2)


def kinematics_readings(lower, upper, paths=(), seed: int = 0, n_random: int = 12, path_samples: int = 6,
                        arm: Optional["ReferenceArm"] = None) -> List[Tuple[str, np.ndarray]]:
    """The readings of the kinematics checks: those of :func:`joint_configurations`, without a
    frame rotation within HALF_TURN_TOL (1e-6 rad) of 0 or pi in the 5b model (YOUBOT_5B) or the
    5d reference (``arm.model``, base included, when an arm is given, else YOUBOT_5D).

    Home is left out (5b frame 4 is a half turn whenever q1 = 0, frame 5 too at home: the probes
    cover home).  Any other excluded reading is replaced by a nearby one: every joint moved 0.02
    rad (else 0.05, 0.1, 0.2) towards the middle of its range, the label saying so.  A reading
    equal to an earlier one is left out.  Deterministic for a seed.
    """
    lo, hi = _limits(lower, upper)
    models = _reference_models(arm)
    mid = 0.5 * (lo + hi)
    out = []
    seen = set()

    def add(label, q):
        key = tuple(np.asarray(q, dtype=float).tolist())
        if key not in seen:                 # "lower limits" can be "joint 3 at its lower limit"
            seen.add(key)
            out.append((label, q))

    for label, q in joint_configurations(lower, upper, paths, seed, n_random, path_samples):
        if _avoids_half_turns(q, models):
            add(label, q)
            continue
        if label == "home":
            continue
        direction = np.where(mid >= q, 1.0, -1.0)
        for step in _NUDGES:
            moved = np.clip(q + step * direction, lo, hi)
            if _avoids_half_turns(moved, models):
                add("%s, moved %g rad inside (a frame at 0 or 180 deg there)" % (label, step), moved)
                break
    return out


def _skew(F) -> np.ndarray:
    R = F[..., :3, :3]
    return np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)


def _half_turn_on_joint(model, base_q, j, k, lo, hi, samples=721):
    """A reading (base_q with joint j changed within [lo, hi]) where frame k of ``model`` is a
    half turn to 1e-12 rad, or None.  Along the joint the skew vector of frame k passes through
    zero and changes sign at a half turn: a bracket of that sign change, then bisection."""
    t = np.linspace(lo, hi, samples)
    Q = np.tile(np.asarray(base_q, dtype=float), (samples, 1))
    Q[:, j] = t
    F = dh.fkine_batch_all(model, Q)[:, k]
    a = _angles(F)
    v = _skew(F)
    for i in range(samples - 1):
        if a[i] < _PI / 2 or float(np.dot(v[i], v[i + 1])) >= 0.0:
            continue
        n = v[i] / np.linalg.norm(v[i])
        t0, t1 = float(t[i]), float(t[i + 1])

        def f(x):
            q = np.array(base_q, dtype=float)
            q[j] = x
            return float(np.dot(_skew(dh.fkine(model, q)[k]), n)), q
        for _ in range(200):
            m = 0.5 * (t0 + t1)
            if m in (t0, t1):
                break
            if f(m)[0] > 0.0:
                t0 = m
            else:
                t1 = m
        for x in (t0, t1):
            val, q = f(x)
            if _PI - float(_angles(dh.fkine(model, q)[k])) <= 1e-12:
                return q
    return None


def half_turn_reading(kind: str, arm: Optional["ReferenceArm"] = None) -> Tuple[str, np.ndarray]:
    """A reading within the URDF limits at which a reference frame of ``kind`` is a rotation of
    exactly pi (to 1e-12 rad), for the row that checks how a node's quaternions fare there.

    kind "5b": home (zeros), where frames 4 and 5 of YOUBOT_5B are half turns.  kind "5d": the
    5d reference (``arm.model`` when given, else YOUBOT_5D): from the middle of the limits, one
    joint moved (arm_joint_5 first, then 4 .. 1) until one frame (5 first) is a half turn.
    Returns (label, q).  ValueError for another kind (or when none is found).
    """
    return half_turn_readings(kind, arm)[0]


def half_turn_readings(kind: str, arm: Optional["ReferenceArm"] = None) -> List[Tuple[str, np.ndarray]]:
    """The readings of :func:`half_turn_reading`, and for 5b a second one away from home.

    A 180 deg rotation where every matrix entry is exact (5b's home) can come out right from an
    arccos-of-the-trace helper by a rounding accident; the same helper at a half turn reached
    through other joint angles gives a wrong axis.  kind "5b": home, then (from the middle of the
    5d limits, the readings the checker sends to both arms) one joint moved until a frame of
    YOUBOT_5B (5 first) is a half turn.  kind "5d": one reading, as :func:`half_turn_reading`.
    ValueError for another kind (or when none is found).
    """
    if kind not in ("5b", "5d"):
        raise ValueError("kind: expected '5b' or '5d', got %r" % (kind,))
    out = []
    if kind == "5b":
        q = np.zeros(len(JOINT_NAMES))
        frames = [i + 1 for i, a in enumerate(_angles(dh.fkine(YOUBOT_5B, q))) if _PI - a <= 1e-12]
        out.append(("home: frames %s of the 5b model at 180 deg" % " and ".join(map(str, frames)), q))
    model = YOUBOT_5B if kind == "5b" else (arm.model if arm is not None else YOUBOT_5D)
    lower = arm.chain.lower if arm is not None else YOUBOT_5D.lower
    upper = arm.chain.upper if arm is not None else YOUBOT_5D.upper
    lo, hi = _limits(lower, upper)
    base = 0.5 * (lo + hi)
    what = "the 5b model" if kind == "5b" else "the 5d reference"
    for k in range(4, -1, -1):
        for j in range(k, -1, -1):
            q = _half_turn_on_joint(model, base, j, k, lo[j], hi[j])
            if q is not None:
                out.append(("%s = %.6f rad: frame %d of %s at 180 deg" % (JOINT_NAMES[j], q[j], k + 1, what), q))
                return out
    if out:
        return out
    raise ValueError("no reading within the limits puts a 5d reference frame at 180 deg")


# --------------------------------------------------------------------------------------------
# Q5: the chain of a node's frames
# --------------------------------------------------------------------------------------------
def _rz4(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    T = np.eye(4)
    T[0, 0], T[0, 1], T[1, 0], T[1, 1] = c, -s, s, c
    return T


def _rigid_inv(T) -> np.ndarray:
    out = np.eye(4)
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def _finite_frames(F) -> bool:
    return bool(np.isfinite(F).all())


def _observations(observations) -> List[Tuple[str, np.ndarray, np.ndarray]]:
    """(label, q, F) of the observations that have frames ((label, q, F[, ...]) tuples)."""
    out = []
    for o in observations:
        label, q, F = o[0], o[1], o[2]
        if F is None:
            continue
        out.append((str(label), np.asarray(q, dtype=float), np.asarray(F, dtype=float)))
    return out


@dataclass(frozen=True, eq=False)
class ChainFit:
    """The constants of a node's frame chain, ``C_j = Rz(-p_j q_j) F_{j-1}^-1 F_j`` (F_0 = I).

    polarity: p_j (+1 or -1), j = 1..5; constants: (5, 4, 4), the C_j estimated over the
    readings (the mean, its rotation made orthonormal); spread_position [m] and spread_angle
    [rad]: per joint, the largest difference of one reading's C_j from the estimate (inf for
    non-finite frames); worst: per joint, the reading text where that difference is largest;
    labels and q: the readings used; deviations: (N, 5, 2) per reading and joint, (position [m],
    angle [rad]).
    """

    polarity: Tuple[float, ...]
    constants: np.ndarray
    spread_position: Tuple[float, ...]
    spread_angle: Tuple[float, ...]
    worst: Tuple[str, ...]
    labels: Tuple[str, ...]
    q: np.ndarray
    deviations: np.ndarray

    @property
    def readings(self) -> int:
        return len(self.labels)

    def constant(self, pos_tol: float = POS_TOL, ang_tol: float = ANG_TOL) -> bool:
        """Every C_j the same at every reading (within pos_tol [m] and ang_tol [rad])."""
        return all(p <= pos_tol and a <= ang_tol for p, a in zip(self.spread_position, self.spread_angle))

    def predict(self, q) -> np.ndarray:
        """The frames (5, 4, 4) base_link -> frame i the node's own table gives at reading q:
        F_j = F_{j-1} Rz(p_j q_j) C_j."""
        q = _five(q)
        out = np.empty((5, 4, 4))
        T = np.eye(4)
        for j in range(5):
            T = T @ _rz4(self.polarity[j] * q[j]) @ self.constants[j]
            out[j] = T
        return out

    def home(self) -> np.ndarray:
        """The predicted frames at q = 0 (the home reading)."""
        return self.predict(np.zeros(5))


def _chain_terms(obs, j, p):
    """C_j at each reading for polarity p: (N, 4, 4)."""
    out = np.empty((len(obs), 4, 4))
    for r, (_, q, F) in enumerate(obs):
        prev = _EYE4 if j == 0 else F[j - 1]
        if not (_finite_frames(prev) and _finite_frames(F[j])):
            out[r] = np.nan
            continue
        out[r] = _rz4(-p * q[j]) @ _rigid_inv(prev) @ F[j]
    return out


def _estimate(C):
    good = np.isfinite(C).all(axis=(1, 2))
    est = np.eye(4)
    if good.any():
        est[:3, 3] = C[good, :3, 3].mean(axis=0)
        est[:3, :3] = _project_rotation(C[good, :3, :3].mean(axis=0))
    dev = np.full((len(C), 2), math.inf)
    for r in np.flatnonzero(good):
        dev[r, 0] = float(np.linalg.norm(C[r, :3, 3] - est[:3, 3]))
        dev[r, 1] = _rotation_angle(est[:3, :3].T @ C[r, :3, :3])
    return est, dev


def fit_chain(observations, polarity_free: bool = False) -> Optional[ChainFit]:
    """Fit the chain of a node's frames (see :class:`ChainFit`).

    observations: (label, q (5,), F (5, 4, 4) or None[, ...]) tuples, F the frames at reading q;
    entries without frames are ignored.  polarity_free: try p_j = +1 and -1 for each joint and
    keep the one that makes C_j the most constant (5d: the URDF's joints 1 and 5 turn about -z);
    else p_j = +1 (5b: the readings are the DH joint variables).  None when there are no frames.
    """
    obs = _observations(observations)
    if not obs:
        return None
    consts, pol, spread_p, spread_a, worst, devs = [], [], [], [], [], []
    texts = [_reading_text(lb, q) for lb, q, _ in obs]
    for j in range(5):
        best = None
        for p in ((1.0, -1.0) if polarity_free else (1.0,)):
            est, dev = _estimate(_chain_terms(obs, j, p))
            score = float(np.max(np.maximum(dev[:, 0] / POS_TOL, dev[:, 1] / ANG_TOL)))
            if best is None or score < best[0]:
                best = (score, p, est, dev)
        _, p, est, dev = best
        consts.append(est)
        pol.append(p)
        devs.append(dev)
        spread_p.append(float(np.max(dev[:, 0])))
        spread_a.append(float(np.max(dev[:, 1])))
        k = int(np.argmax(np.maximum(dev[:, 0] / POS_TOL, dev[:, 1] / ANG_TOL)))
        worst.append(texts[k])
    return ChainFit(tuple(pol), np.array(consts), tuple(spread_p), tuple(spread_a), tuple(worst),
                    tuple(lb for lb, _, _ in obs), np.array([q for _, q, _ in obs]),
                    np.stack(devs, axis=1))


def frames_error(F, G) -> Tuple[float, float]:
    """(position error [m], angle error [rad]) between two sets of frames F and G ((n, 4, 4) or
    (4, 4)), the largest over the frames; a non-finite frame gives inf."""
    F = np.asarray(F, dtype=float).reshape(-1, 4, 4)
    G = np.asarray(G, dtype=float).reshape(-1, 4, 4)
    if F.shape != G.shape:
        raise ValueError("frames_error: %d frames against %d" % (len(F), len(G)))
    pos, ang = 0.0, 0.0
    for A, B in zip(F, G):
        if not (_finite_frames(A) and _finite_frames(B)):
            return math.inf, math.inf
        pos = max(pos, float(np.linalg.norm(A[:3, 3] - B[:3, 3])))
        ang = max(ang, _rotation_angle(A[:3, :3].T @ B[:3, :3]))
    return pos, ang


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

    def links(self, q) -> np.ndarray:
        """Poses (6, 4, 4) of arm_link_1..arm_link_5 and arm_link_ee in base_link at reading q."""
        return urdf_dh.urdf_chain_fk(self.chain, q)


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

    def __init__(self, what, tol, unit, key=""):
        self.what, self.tol, self.unit, self.key = what, tol, unit, key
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

    @property
    def ratio(self):
        return self.value / self.tol

    def line(self):
        return "%s: worst %.3g %s at %s%s" % (self.what, self.value, self.unit, self.where,
                                             "" if self.ok else " (%d of %d readings off)" % (self.bad, self.count))

    def failure(self):
        return Failure(self.what, self.where, "%.4g %s" % (self.value, self.unit), "<= %g %s" % (self.tol, self.unit),
                       "%d of %d readings" % (self.bad, self.count))


def _violations(bad, total, shown=3):
    """'2 of 11 properties violated: A (worst 0.01 m); B (worst 0.3 rad)' (at most ``shown``)."""
    parts = ["%s (worst %.3g %s)" % (w.what, w.value, w.unit) for w in bad[:shown]]
    more = "; and %d more" % (len(bad) - shown) if len(bad) > shown else ""
    return "%d of %d properties violated: %s%s" % (len(bad), total, "; ".join(parts), more)


def _reading_text(label, q):
    return "%s q = %s" % (label, format_numbers(q, 4))


def _home_origins(home) -> Optional[np.ndarray]:
    """(5, 3) origins from ``home``: (5, 3) origins or (5, 4, 4) frames; None stays None."""
    if home is None:
        return None
    H = np.asarray(home, dtype=float)
    if H.shape == (5, 4, 4):
        return H[:, :3, 3].copy()
    if H.shape == (5, 3):
        return H.copy()
    raise ValueError("home: expected the (5, 3) origins or (5, 4, 4) frames at the home reading, got shape %s"
                     % (H.shape,))


# --------------------------------------------------------------------------------------------
# Q5: 5b
# --------------------------------------------------------------------------------------------
def _level_a_5b(obs, home=None):
    """The level (a) properties of 5b frames (see the module doc): (worsts, detail lines)."""
    fit = fit_chain(obs)
    chain = []
    for j in range(5):
        chain.append(_Worst("joint %d: Rz(-q%d) F%d^-1 F%d the same at every reading (position)" % (j + 1, j + 1, j, j + 1),
                            POS_TOL, "m", "chain"))
        chain.append(_Worst("joint %d: Rz(-q%d) F%d^-1 F%d the same at every reading (rotation)" % (j + 1, j + 1, j, j + 1),
                            ANG_TOL, "rad", "chain"))
    texts = [_reading_text(lb, q) for lb, q, _ in obs]
    for r, where in enumerate(texts):
        for j in range(5):
            chain[2 * j].add(fit.deviations[r, j, 0], where)
            chain[2 * j + 1].add(fit.deviations[r, j, 1], where)
    stack = _Worst("home stack on the z axis at %s m" % format_numbers(HOME_STACK_5B, 4), POS_TOL, "m", "stack")
    H = _home_origins(home)
    at_home = [o for o in obs if not np.any(o[1])]
    if H is not None:
        source, where = "the home probe", "home (the probe) q = (0, 0, 0, 0, 0)"
    elif at_home:
        H = at_home[0][2][:, :3, 3]
        source, where = "the home reading", _reading_text(at_home[0][0], at_home[0][1])
    else:
        # the node's own chain carried to q = 0, each C_j from the reading with q_j nearest 0
        # (for a chain that is the same at every reading, any reading gives the same home)
        T = np.eye(4)
        H = np.empty((5, 3))
        for j in range(5):
            r = int(np.argmin([abs(float(q[j])) for _, q, _ in obs]))
            T = T @ _chain_terms(obs[r:r + 1], j, 1.0)[0]
            H[j] = T[:3, 3]
        source = ("a prediction of the frames' own chain (no frames at the home reading), each link "
                  "taken at the reading where its joint is nearest 0")
        where = "home predicted by the chain"
    err = max(float(np.linalg.norm(H[i] - (0.0, 0.0, HOME_STACK_5B[i]))) for i in range(5))
    stack.add(err if np.isfinite(H).all() else math.inf, where)
    dists = [_Worst("|o%d o%d| = %.3f m" % (i + 1, i + 2, d), POS_TOL, "m", "distance")
             for i, d in enumerate(LINK_DISTANCES_5B)]
    plane = _Worst("origins in the vertical plane of joint 1", POS_TOL, "m", "plane")
    turn1 = _Worst("the plane turns with joint 1", ANG_TOL, "rad", "plane")
    bends = [_Worst("angle at joint %d = |q%d|" % (j, j), ANG_TOL, "rad", "bend") for j in (2, 3, 4)]
    z45 = _Worst("frame 5's z parallel to frame 4's z (either direction)", ANG_TOL, "rad", "z5")
    plane_offset = None
    for (lb, q, F), where in zip(obs, texts):
        o = F[:, :3, 3]
        for i, w in enumerate(dists):
            w.add(abs(np.linalg.norm(o[i + 1] - o[i]) - LINK_DISTANCES_5B[i]), where)
        if not np.isfinite(F).all():
            for w in [plane, turn1, z45] + bends:
                w.add(math.inf, where)
            continue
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
        tilt = _angle(F[3][:3, 2], F[4][:3, 2])
        z45.add(min(tilt, _PI - tilt), where)
    worsts = chain + [stack] + dists + [plane, turn1] + bends + [z45]
    details = ["home stack from %s" % source] + [w.line() for w in worsts]
    return worsts, details


def _theta1_offset(obs, model=YOUBOT_5B):
    """The constant turn delta about base z with frames = Rz(delta) . model frames, from the
    origins: (delta [rad], positions match after the turn, rotations match too) or None when the
    turn is not constant over the readings or the arm's origins are all on the z axis."""
    deltas = []
    for _, q, F in obs:
        ref = dh.fkine(model, q)
        m, o = ref[:, :2, 3], F[:, :2, 3]
        if not np.isfinite(o).all():
            return None
        cross = float(np.sum(m[:, 0] * o[:, 1] - m[:, 1] * o[:, 0]))
        dot = float(np.sum(m[:, 0] * o[:, 0] + m[:, 1] * o[:, 1]))
        if math.hypot(cross, dot) < 1e-4:
            continue
        deltas.append(math.atan2(cross, dot))
    if not deltas:
        return None
    delta = math.atan2(sum(math.sin(d) for d in deltas), sum(math.cos(d) for d in deltas))
    if max(abs(_wrap(d - delta)) for d in deltas) > ANG_TOL:
        return None
    turn = _rz4(delta)
    pos_ok = rot_ok = True
    for _, q, F in obs:
        p, a = frames_error(np.einsum("ij,njk->nik", turn, dh.fkine(model, q)), F)
        pos_ok = pos_ok and p <= POS_TOL
        rot_ok = rot_ok and a <= ANG_TOL
    return delta, pos_ok, rot_ok


def _theta1_named(obs) -> str:
    """The theta1-offset sentence when the frames are the model's turned by a constant angle about
    base z (positions and rotations; a mirrored table's positions can match a half turn while its
    rotations do not: that one is not named), else ""."""
    found = _theta1_offset(obs)
    if found is None or not (found[1] and found[2]) or abs(found[0]) <= ANG_TOL:
        return ""
    deg = math.degrees(found[0])
    return ("at q1 = 0 the arm's plane is at azimuth %.4g deg, the model's at 0 deg (a theta1 offset of "
            "%.4g deg)" % (deg, deg))


def grade_5b(part: str, observations, home=None) -> List[Check]:
    """Checks of 5b frames: level (a) "5b geometry (a)" (FAIL on any violation) and level (b)
    "5b model (b)" (ADVICE when the frames differ from this package's 5b model, never FAIL).

    observations: (label, q (5,), frames[, ...]) tuples, frames a (5, 4, 4) array of base_link ->
    frame i poses at reading q, or None when no frame came for that reading (ignored here).
    home: the (5, 3) origins (or (5, 4, 4) frames) at the home reading (the probes), or None:
    then a home reading among the observations, else the frames the chain predicts at home (the
    details say which) give the home stack.
    Level (a) properties: see the module doc.  Level (b): position and rotation of each frame
    against YOUBOT_5B; a constant turn about base z is named (a theta1 offset) in the summary and
    the diagnosis.
    """
    obs = _observations(observations)
    if not obs:
        return [Check(part, "5b geometry (a)", FAIL, "no frames to check"),
                Check(part, "5b model (b)", ADVICE, "no frames to check")]
    worsts, details = _level_a_5b(obs, home)
    bad = [w for w in worsts if not w.ok]
    a_summary = ("%d readings: the geometry of the coursework figure holds" % len(obs) if not bad
                 else _violations(bad, len(worsts)))
    checks = [Check(part, "5b geometry (a)", PASS if not bad else FAIL, a_summary,
                    [w.failure() for w in bad], details=details, cases=len(obs))]
    # level (b)
    pos = [_Worst("frame %d position" % (i + 1), POS_TOL, "m") for i in range(5)]
    rot = [_Worst("frame %d rotation" % (i + 1), ANG_TOL, "rad") for i in range(5)]
    for lb, q, F in obs:
        where = _reading_text(lb, q)
        ref = dh.fkine(YOUBOT_5B, q)
        for i in range(5):
            p, a = frames_error(ref[i], F[i])
            pos[i].add(p, where)
            rot[i].add(a, where)
    worsts_b = [w for pair in zip(pos, rot) for w in pair]
    bad_b = [w for w in worsts_b if not w.ok]
    diagnosis = ""
    if not bad_b:
        summary = "frames equal this package's 5b model"
    else:
        summary = ("frames differ from this package's 5b model (%s); a table with other twist signs can "
                   "still be right, see level (a)" % ", ".join(w.what for w in bad_b))
        diagnosis = _theta1_named(obs)
        if diagnosis:
            summary = "frames differ from this package's 5b model: %s" % diagnosis
    checks.append(Check(part, "5b model (b)", PASS if not bad_b else ADVICE, summary,
                        [w.failure() for w in bad_b], diagnosis, details=[w.line() for w in worsts_b],
                        cases=len(obs)))
    return checks


# --------------------------------------------------------------------------------------------
# Q5: 5d
# --------------------------------------------------------------------------------------------
def _first_finite(obs):
    """The first observation whose frames are all finite (else the first one)."""
    for o in obs:
        if _finite_frames(o[2]):
            return o
    return obs[0]


def _baseline_5d(obs, home):
    """The reading the fixed-in-link poses are compared with: (text, q of the origins, origins
    (5, 3), q of the rotations, rotations (5, 3, 3)) -- the home frames when given (origins only:
    the rotations from the first reading), else the first reading with (finite) frames."""
    first_lb, first_q, first_F = _first_finite(obs)
    first = _reading_text(first_lb, first_q)
    if home is not None:
        H = np.asarray(home, dtype=float)
        if H.shape == (5, 4, 4):
            return "the home probe", np.zeros(5), H[:, :3, 3], np.zeros(5), H[:, :3, :3]
        return ("the home probe (origins; rotations: %s)" % first, np.zeros(5), _home_origins(H),
                first_q, first_F[:, :3, :3])
    return first, first_q, first_F[:, :3, 3], first_q, first_F[:, :3, :3]


def _link_of(i):
    return "arm_link_%d" % (i + 1)


def _level_a_5d(arm: "ReferenceArm", obs, home=None):
    """The level (a) properties of 5d frames (see the module doc): (worsts, detail lines)."""
    names = arm.chain.joint_names
    lines = [_Worst("frame %d z axis on the axis line of %s" % (i + 1, names[i + 1]), POS_TOL, "m", "line")
             for i in range(4)]
    lines.append(_Worst("frame 5 origin on the axis line of %s" % names[4], POS_TOL, "m", "line"))
    along = [_Worst("frame %d z axis along %s" % (i + 1, names[min(i + 1, 4)]), ANG_TOL, "rad", "line")
             for i in range(5)]
    fix_p = [_Worst("frame %d fixed in %s (position)" % (i + 1, _link_of(i)), POS_TOL, "m", "fixed") for i in range(5)]
    fix_r = [_Worst("frame %d fixed in %s (rotation)" % (i + 1, _link_of(i)), ANG_TOL, "rad", "fixed")
             for i in range(5)]
    text, q0, O0, qr, R0 = _baseline_5d(obs, home)
    L0 = arm.links(q0)
    Lr = arm.links(qr)
    rel_p0 = [(_rigid_inv(L0[i]) @ np.append(O0[i], 1.0))[:3] for i in range(5)]
    rel_r0 = [Lr[i][:3, :3].T @ R0[i] for i in range(5)]
    for lb, q, F in obs:
        where = _reading_text(lb, q)
        if not np.isfinite(F).all():
            for w in lines + along + fix_p + fix_r:
                w.add(math.inf, where)
            continue
        pts, dirs, _ = arm.axes(q)
        for i in range(4):
            d, a, _ = _line_gap(F[i][:3, 3], F[i][:3, 2], pts[i + 1], dirs[i + 1])
            lines[i].add(d, where)
            along[i].add(a, where)
        u = dirs[4] / np.linalg.norm(dirs[4])
        r = F[4][:3, 3] - pts[4]
        lines[4].add(float(np.linalg.norm(r - np.dot(r, u) * u)), where)
        z5 = F[4][:3, 2]
        along[4].add(math.atan2(np.linalg.norm(np.cross(z5, u)), abs(float(np.dot(z5, u)))), where)
        L = arm.links(q)
        for i in range(5):
            inv = _rigid_inv(L[i])
            fix_p[i].add(float(np.linalg.norm((inv @ F[i])[:3, 3] - rel_p0[i])), where)
            fix_r[i].add(_rotation_angle(rel_r0[i].T @ (L[i][:3, :3].T @ F[i][:3, :3])), where)
    worsts = [w for pair in zip(lines, along) for w in pair] + [w for pair in zip(fix_p, fix_r) for w in pair]
    details = ["fixed in the links: compared with %s" % text] + [w.line() for w in worsts]
    return worsts, details


def _frame5_place(arm, q, F) -> str:
    """Where frame 5 is relative to arm_link_ee, along joint 5's axis, with its d5 and the d5 of
    the joint positions (frame 5 at arm_link_ee): "frame 5 at arm_link_5 (d5 = 0.130 m); on the
    joint positions it is at arm_link_ee (d5 = 0.185 m)"."""
    L = arm.links(q)
    ee, l5 = L[5][:3, 3], L[4][:3, 3]
    u = ee - l5
    length = float(np.linalg.norm(u))
    u = u / length
    r = F[4][:3, 3] - ee
    s = float(np.dot(r, u))
    off = float(np.linalg.norm(r - s * u))
    if off > POS_TOL:
        return "frame 5 is %.3f m from arm_link_ee, %.3f m off joint 5's axis" % (float(np.linalg.norm(r)), off)
    if abs(s) <= POS_TOL:
        return "frame 5 is at arm_link_ee"
    # d5 runs along frame 4's z axis, joint 5's axis, from frame 4's origin to frame 5's
    d5 = float(arm.model.d[4])
    z4 = dh.fkine(arm.model, q)[3][:3, 2]
    mine = d5 + s * float(np.sign(np.dot(u, z4)) or 1.0)
    where = ("at arm_link_5" if abs(s + length) <= POS_TOL else
             "%.3f m %s arm_link_ee on joint 5's axis" % (abs(s), "before" if s < 0 else "past"))
    return "frame 5 %s (d5 = %.3f m); on the joint positions it is at arm_link_ee (d5 = %.3f m)" % (
        where if where.startswith("at ") else "is " + where, mine, d5)


def grade_5d(part: str, arm: ReferenceArm, observations, home=None) -> List[Check]:
    """Checks of 5d frames (see :func:`grade_5b` for ``observations``): level (a) "5d DH frames
    (a)", valid DH frames of the URDF arm (FAIL on violation), and level (b) "5d joint positions
    (b)", origins on those of the DH frames derived from the URDF, frame 5 at arm_link_ee (ADVICE
    when off, never FAIL).

    home: the (5, 4, 4) frames at the home reading (the probes; or their (5, 3) origins, then the
    rotations' baseline is the first reading), or None: the fixed-in-link poses are then compared
    with the first reading with frames (never left out).
    Level (a): frame i's z axis on the line of joint i+1's axis (i = 1..4, either direction),
    frame 5's origin on joint 5's axis line with its z along it, every frame fixed in its link.
    """
    obs = _observations(observations)
    if not obs:
        return [Check(part, "5d DH frames (a)", FAIL, "no frames to check"),
                Check(part, "5d joint positions (b)", ADVICE, "no frames to check")]
    worsts, details = _level_a_5d(arm, obs, home)
    bad = [w for w in worsts if not w.ok]
    checks = [Check(part, "5d DH frames (a)", PASS if not bad else FAIL,
                    "%d readings: valid DH frames of the URDF arm" % len(obs) if not bad else
                    _violations(bad, len(worsts)),
                    [w.failure() for w in bad], details=details, cases=len(obs))]
    onj = [_Worst("frame %d origin" % (i + 1), POS_TOL, "m") for i in range(5)]
    for lb, q, F in obs:
        where = _reading_text(lb, q)
        ref = dh.fkine(arm.model, q)
        for i in range(5):
            onj[i].add(frames_error(ref[i], F[i])[0], where)
    bad_b = [w for w in onj if not w.ok]
    lb, q, F = _first_finite(obs)
    place = _frame5_place(arm, q, F) if np.isfinite(F).all() else ""
    if not bad_b:
        summary = "frames on the joint positions (origins of the DH frames derived from the URDF)"
    else:
        summary = "origins off the joint positions: %s" % ", ".join(w.what for w in bad_b)
        if place and not onj[4].ok:
            summary += "; %s" % place
    checks.append(Check(part, "5d joint positions (b)", PASS if not bad_b else ADVICE, summary,
                        [w.failure() for w in bad_b], place if bad_b and not onj[4].ok else "",
                        details=[w.line() for w in onj] + ([place] if place else []), cases=len(obs)))
    return checks


# --------------------------------------------------------------------------------------------
# Q5: naming the mistake
# --------------------------------------------------------------------------------------------
def level_a_failed(kind: str, observations, arm: Optional[ReferenceArm] = None, home=None) -> bool:
    """True when the frames of ``observations`` fail level (a) of ``kind`` ("5b" / "5d"; 5d
    needs ``arm``), as :func:`grade_5b` / :func:`grade_5d` grade it (no frames: True)."""
    obs = _observations(observations)
    if not obs:
        return True
    if kind == "5b":
        worsts = _level_a_5b(obs, home)[0]
    elif kind == "5d":
        if arm is None:
            raise ValueError("diagnose_frames: kind '5d' needs the reference arm")
        worsts = _level_a_5d(arm, obs, home)[0]
    else:
        raise ValueError("kind: expected '5b' or '5d', got %r" % (kind,))
    return not all(w.ok for w in worsts)


def frames_table(kind: str, observations, arm: Optional[ReferenceArm] = None, home=None,
                 failed: Optional[bool] = None) -> Tuple[Optional[Table], Optional[Diagnosis]]:
    """The table a node's frames implement (:func:`cw1.checking.identify.identify_table`) and its
    diagnosis against the reference family (:func:`cw1.checking.diagnose.diagnose_table`), or
    (None, None) without frames.

    kind, observations, arm, home: as for :func:`diagnose_frames`; failed: whether level (a)
    failed, when the caller has graded it (else graded here).  The diagnosis names differences
    only when level (a) failed.
    """
    if kind not in ("5b", "5d"):
        raise ValueError("kind: expected '5b' or '5d', got %r" % (kind,))
    if kind == "5d" and arm is None:
        raise ValueError("diagnose_frames: kind '5d' needs the reference arm")
    obs = _observations(observations)
    if not obs:
        return None, None
    if failed is None:
        failed = level_a_failed(kind, obs, arm, home)
    table = identify_table(obs)
    return table, diagnose_table(kind, table, arm.model if arm is not None else None, failed)


def frames_diagnosis(kind: str, observations, arm: Optional[ReferenceArm] = None, home=None,
                     failed: Optional[bool] = None) -> Tuple[List[str], Optional[Dict]]:
    """(the sentences of :func:`diagnose_frames`, the table for the --json result) of a Q5
    part: the table a plain dict as :func:`cw1.checking.diagnose.table_json` gives it (None
    without frames).  failed: whether level (a) failed, when the caller graded it (else graded
    here)."""
    obs = _observations(observations)
    if failed is None:
        failed = level_a_failed(kind, obs, arm, home)
    table, diagnosis = frames_table(kind, obs, arm, home, failed)
    if diagnosis is None:
        return [], None
    if not failed:
        named = _theta1_named(obs) if kind == "5b" else ""
        notes = [named] if named else []
    else:
        notes = list(diagnosis.causes)
    return notes, table_json(table, diagnosis)


def diagnose_frames(kind: str, observations, arm: Optional[ReferenceArm] = None, home=None) -> List[str]:
    """Sentences naming the mistakes of wrong frames ([] when there is nothing to name).

    kind: "5b" or "5d" (5d needs ``arm``).  observations: (label, q (5,), frames (5, 4, 4) or
    None[, ...]) tuples as for :func:`grade_5b` (a fourth element, e.g. the message sent, is
    ignored).  home: as for :func:`grade_5b` / :func:`grade_5d`.

    The node's own table is identified from its frames and compared, parameter by parameter,
    with the nearest table level (a) accepts (:func:`frames_table`); when level (a) fails, every
    difference is named (frames without rotation, millimetres, readings as degrees, modified DH,
    a frame turning with another joint, joints turned the other way, each wrong a, alpha, d,
    theta with both values).  When level (a) holds, nothing is named but, for 5b, a theta1
    offset (a constant turn of the whole arm about base z, level (b)).
    """
    if kind not in ("5b", "5d"):
        raise ValueError("kind: expected '5b' or '5d', got %r" % (kind,))
    if kind == "5d" and arm is None:
        raise ValueError("diagnose_frames: kind '5d' needs the reference arm")
    return frames_diagnosis(kind, observations, arm, home)[0]


# --------------------------------------------------------------------------------------------
# Q5: finding the frames
# --------------------------------------------------------------------------------------------
_NUMBERED = re.compile(r"^(.*?)(\d+)$")


def frame_sets(names: Sequence[str]) -> Dict[str, List[str]]:
    """The complete sets of five frames named ``<prefix>1`` .. ``<prefix>5`` (the prefix may end
    in "_") among ``names``: {pattern: [the five names]}, pattern = prefix + "{i}" (braces in the
    prefix doubled), sorted by pattern.  E.g. "arm5b_link_{i}", "fkine_link{i}", "A{i}"; a
    prefix with only some of 1..5 is left out."""
    found: Dict[str, set] = {}
    for name in names:
        m = _NUMBERED.match(str(name))
        if not m or m.group(2) not in ("1", "2", "3", "4", "5"):
            continue
        found.setdefault(m.group(1), set()).add(int(m.group(2)))
    out = {}
    for prefix in sorted(found):
        if found[prefix] >= {1, 2, 3, 4, 5}:
            pattern = prefix.replace("{", "{{").replace("}", "}}") + "{i}"
            out[pattern] = [prefix + str(i) for i in range(1, 6)]
    return out


#: question_from_home: how near [m] the home frames must be to a question's.
_HOME_NEAR = 0.01


def question_from_home(home_origins, arm: Optional[ReferenceArm] = None) -> Optional[str]:
    """Which arm a set's frames at the home reading belong to: "5b", "5d" or None.

    home_origins: (5, 3) origins (or (5, 4, 4) frames) at q = 0 [m].  "5b": every origin within
    1 cm of the base z axis and frame 5 within 1 cm of (0, 0, 0.655) (the stack of the figure).
    "5d": frame 5 within 1 cm of arm_link_ee or of arm_link_5, or frames 1..4 within 1 cm of the
    derived DH frames (``arm.model``, else YOUBOT_5D) at home.  None when neither or both, or the
    origins are not finite.
    """
    O = _home_origins(home_origins)
    if O is None or not np.isfinite(O).all():
        return None
    is_5b = (float(np.max(np.linalg.norm(O[:, :2], axis=1))) <= _HOME_NEAR
             and float(np.linalg.norm(O[4] - (0.0, 0.0, HOME_STACK_5B[4]))) <= _HOME_NEAR)
    model = arm.model if arm is not None else YOUBOT_5D
    D = dh.fkine(model, np.zeros(5))[:, :3, 3]
    ends = [D[4]]
    if arm is not None:
        L = arm.links(np.zeros(5))
        ends = [L[5][:3, 3], L[4][:3, 3]]
    is_5d = (any(float(np.linalg.norm(O[4] - e)) <= _HOME_NEAR for e in ends)
             or float(np.max(np.linalg.norm(O[:4] - D[:4], axis=1))) <= _HOME_NEAR)
    if is_5b == is_5d:
        return None
    return "5b" if is_5b else "5d"


def part_for_file(name: str) -> Optional[str]:
    """The part a node file or node name answers: "q4", "q5b", "q5d" or None.

    The rule, on the base name, case-insensitive, first match wins: contains "q4" -> "q4",
    contains "5b" -> "q5b", contains "5d" -> "q5d" (cw1q4_node.py, cw1q5b_node.py,
    /cw1q5d_node).
    """
    base = os.path.basename(str(name).rstrip("/")).lower()
    if "q4" in base:
        return "q4"
    if "5b" in base:
        return "q5b"
    if "5d" in base:
        return "q5d"
    return None

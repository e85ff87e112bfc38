"""Grading a coursework-1 submission: what an answer must satisfy (pure Python + numpy, no ROS).

The ROS side (:mod:`cw1_ros.checker`) asks a submission's services and reads its tf frames; this
module decides whether the answers are right, the way a marker would: by what an answer means,
not by the digits of one convention.

Q4, rotation services (quaternions ``(x, y, z, w)``, radians; see :mod:`cw1.rotations`):

* ``quat2zyx``: the answer ``(x, y, z)`` must satisfy ``Rz(z) Ry(y) Rx(x) = R(q)`` within
  ``ROT_TOL`` (largest matrix entry difference) with ``x, z`` in [-pi, pi] and ``y`` in
  [-pi/2, pi/2] (``RANGE_SLACK`` allowed for rounding).
* ``quat2rodrigues``: the rotation vector ``v`` must satisfy ``exp(v) = R(q)`` within ``ROT_TOL``
  and ``|v| <= pi`` (so q and -q give the same vector).
* ``rotmat2quat``: the quaternion must be unit within ``UNIT_TOL`` and give the matrix back;
  q and -q are both right.
* Tiny angles (1e-9 rad) are judged relative to their size (``TINY_REL_TOL``): a matrix error
  of 1e-9 would pass ``ROT_TOL`` while the answer is 100 % wrong.
* An answer within ``ROT_TOL`` but farther than ``PRECISION_TOL`` from exact is reported as
  advice (precision lost, typically ``asin`` next to gimbal lock).

Q5, tf frames ``base_link -> frame i`` (metres, radians; readings ``q`` are what the checker
publishes on ``/joint_states``):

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

Each check returns a :class:`Check`; a failing case keeps its input, answer, expected value and
error (:class:`Failure`); :func:`diagnose_zyx` and friends name the usual mistakes when an answer
matches one (degrees for radians, a quaternion read w-first, theta = 2 acos(w) for w < 0,
joints taken by index, a missing polarity, a wrong d_i).

Field layouts: :func:`map_layout` maps the fields of any service request or response (a list of
``(name, type)`` as in a genpy class's ``__slots__`` / ``_slot_types``) to the values checked, or
raises :class:`LayoutError` naming the fields it saw.  The :class:`Layout` it returns fills or
reads message objects by attribute access only (no ROS import).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np

from cw1 import dh, rotations, urdf_dh
from cw1.models import JOINT_NAMES, YOUBOT_5B

__all__ = [
    "ROT_TOL", "PRECISION_TOL", "RANGE_SLACK", "TINY_REL_TOL", "UNIT_TOL", "POS_TOL", "ANG_TOL",
    "PASS", "FAIL", "ADVICE", "ERROR",
    "IDENTITY", "RANDOM", "SIGN", "GIMBAL", "NEAR_GIMBAL", "TINY", "HALF_TURN", "NEGATIVE_W",
    "NON_UNIT", "ROTATION_CATEGORIES", "ADVICE_CATEGORIES",
    "HOME_STACK_5B", "LINK_DISTANCES_5B", "GRIPPER_JOINTS",
    "Failure", "Check", "LayoutError", "Layout", "map_layout",
    "RotationCase", "quaternion_cases", "matrix_cases",
    "judge_zyx", "judge_rotvec", "judge_quat", "diagnose_zyx", "diagnose_rotvec",
    "grade_rotation_service",
    "joint_configurations", "joint_state_order",
    "ReferenceArm", "reference_arm", "grade_5b", "grade_5d", "diagnose_frames",
    "format_numbers",
]

# --------------------------------------------------------------------------------------------
# tolerances and names
# --------------------------------------------------------------------------------------------
#: Q4: largest entry of |R(answer) - R(expected)| accepted.
ROT_TOL = 1e-6
#: Q4: an answer farther than this from exact (but within ROT_TOL) is reported as advice.  The
#: usual matrix or asin formulas lose about 1e-16 / delta at delta rad from gimbal lock (3e-8 at
#: 1e-8), which passes.
PRECISION_TOL = 1e-7
#: Q4: rounding allowed beyond the angle ranges (pi, pi/2) [rad].
RANGE_SLACK = 1e-9
#: Q4: tiny-angle answers: |answer - exact| <= TINY_REL_TOL * |exact|.
TINY_REL_TOL = 1e-6
#: rotmat2quat: | |q| - 1 | accepted.
UNIT_TOL = 1e-6
#: Q5: positions [m] (3-decimal DH numbers pass, the 2 mm of a wrong d1 does not).
POS_TOL = 5e-4
#: Q5: angles [rad].
ANG_TOL = 2e-3

PASS, FAIL, ADVICE, ERROR = "PASS", "FAIL", "ADVICE", "ERROR"

IDENTITY = "identity"
RANDOM = "random"
SIGN = "q and -q"
GIMBAL = "pitch +-90 deg"
NEAR_GIMBAL = "pitch within 1e-7 of +-90 deg"
TINY = "tiny angles"
HALF_TURN = "half turns"
NEGATIVE_W = "w < 0"
NON_UNIT = "non-unit input"
ROTATION_CATEGORIES = (IDENTITY, RANDOM, SIGN, GIMBAL, NEAR_GIMBAL, TINY, HALF_TURN, NEGATIVE_W,
                       NON_UNIT)
#: Categories whose failures are advice (the coursework does not ask for them).
ADVICE_CATEGORIES = (NON_UNIT,)

#: 5b: heights of the frame origins at zero readings [m] (coursework figure).
HOME_STACK_5B = (0.147, 0.302, 0.437, 0.437, 0.655)
#: 5b: distances between consecutive origins 1-2, 2-3, 3-4, 4-5 [m].
LINK_DISTANCES_5B = (0.155, 0.135, 0.0, 0.218)
#: The youBot gripper joints of a real /joint_states (not part of the arm chain).
GRIPPER_JOINTS = ("gripper_finger_joint_l", "gripper_finger_joint_r")

_PI = math.pi


def format_numbers(values, digits=6) -> str:
    """'(0.5, -1, nan)': plain numbers for people to read (never a numpy repr)."""
    if isinstance(values, str):
        return values
    out = []
    for v in np.ravel(np.asarray(values, dtype=float)).tolist():
        out.append("%.*g" % (digits, v) if math.isfinite(v) else str(v))
    return "(" + ", ".join(out) + ")"


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------
@dataclass
class Failure:
    """One failing case: what was sent, what came back, what was expected, by how much."""

    label: str
    given: str
    answer: str
    expected: str
    error: str
    note: str = ""


@dataclass
class Check:
    """One check (one JUnit test case).

    part: what is checked ("Q4 quat2zyx", "Q5b arm5b_link_{i}", ...); name: the category;
    status: PASS, FAIL, ADVICE (a recommendation not met, not a failure) or ERROR (could not be
    checked); summary: one line; failures: the failing cases; diagnosis: the mistake the answers
    match, if any ("" otherwise); details: further lines (per-frame worst errors, ...).
    """

    part: str
    name: str
    status: str
    summary: str
    failures: List[Failure] = field(default_factory=list)
    diagnosis: str = ""
    details: List[str] = field(default_factory=list)
    cases: int = 0


# --------------------------------------------------------------------------------------------
# field layouts
# --------------------------------------------------------------------------------------------
class LayoutError(ValueError):
    """A request or response whose fields cannot be mapped to the values checked."""


_FLOAT_TYPES = ("float64", "float32")
_WRAPPED = "std_msgs/Float64"
_MULTI = "std_msgs/Float64MultiArray"
_QUAT = "geometry_msgs/Quaternion"
_VEC_TYPES = ("geometry_msgs/Vector3", "geometry_msgs/Point")

# What is being mapped: (number of values, names of the values in order, message types holding
# them as x, y, z(, w), alternative scalar names).
_ROLES = {
    "quaternion": (4, ("x", "y", "z", "w"), (_QUAT,), (("qx", "qy", "qz", "qw"),)),
    "zyx": (3, ("x", "y", "z"), _VEC_TYPES, (("roll", "pitch", "yaw"),)),
    "vector": (3, ("x", "y", "z"), _VEC_TYPES, (("rx", "ry", "rz"),)),
    "matrix": (9, tuple("r%d%d" % (i, j) for i in (1, 2, 3) for j in (1, 2, 3)), (), ()),
}
_ROLE_WORDS = {
    "quaternion": "a quaternion (x, y, z, w)",
    "zyx": "three Z-Y-X angles (x, y, z)",
    "vector": "a rotation vector (x, y, z)",
    "matrix": "a rotation matrix (9 numbers, row-major)",
}


def _describe_fields(fields) -> str:
    return ", ".join("%s %s" % (t, n) for n, t in fields) or "no fields"


class Layout:
    """Where the values of one role sit in a message.

    kind: "message" (one sub-message with x, y, z(, w)), "scalars" (float fields), "wrapped"
    (std_msgs/Float64 fields, value in .data), "array" (a float array field) or "multiarray"
    (std_msgs/Float64MultiArray, values in .data).  names: the field name(s), in value order.
    """

    def __init__(self, kind: str, names: Tuple[str, ...], size: int, text: str):
        self.kind = kind
        self.names = names
        self.size = size
        self.text = text

    def __repr__(self):
        return "Layout(%s)" % self.text

    def fill(self, msg, values) -> None:
        """Write the values into a message object (a genpy request) by attribute access."""
        values = [float(v) for v in values]
        if len(values) != self.size:
            raise ValueError("expected %d values, got %d" % (self.size, len(values)))
        if self.kind == "message":
            sub = getattr(msg, self.names[0])
            for name, v in zip("xyzw", values):
                setattr(sub, name, v)
        elif self.kind == "scalars":
            for name, v in zip(self.names, values):
                setattr(msg, name, v)
        elif self.kind == "wrapped":
            for name, v in zip(self.names, values):
                getattr(msg, name).data = v
        elif self.kind == "array":
            setattr(msg, self.names[0], values)
        else:
            getattr(msg, self.names[0]).data = values

    def read(self, msg) -> Tuple[float, ...]:
        """The values of a message object (a genpy response); ValueError if they are not
        ``size`` numbers."""
        if self.kind == "message":
            sub = getattr(msg, self.names[0])
            raw = [getattr(sub, name) for name in "xyzw"[:self.size]]
        elif self.kind == "scalars":
            raw = [getattr(msg, name) for name in self.names]
        elif self.kind == "wrapped":
            raw = [getattr(msg, name).data for name in self.names]
        elif self.kind == "array":
            raw = list(getattr(msg, self.names[0]))
        else:
            raw = list(getattr(msg, self.names[0]).data)
        if len(raw) != self.size:
            raise ValueError("%s holds %d numbers, expected %d" % (self.text, len(raw), self.size))
        try:
            return tuple(float(v) for v in raw)
        except (TypeError, ValueError):
            raise ValueError("%s does not hold numbers: %r" % (self.text, raw)) from None


def map_layout(fields: Sequence[Tuple[str, str]], role: str, where: str = "message") -> Layout:
    """Map the fields of a request or response to the values of ``role``.

    fields: ``(name, type)`` pairs, e.g. ``zip(cls.__slots__, cls._slot_types)``.
    role: "quaternion" (x, y, z, w), "zyx" or "vector" (x, y, z), "matrix" (9, row-major).
    Accepted (first match wins; fields of other types are ignored):
      one geometry_msgs/Quaternion (quaternion) or Vector3 / Point (zyx, vector), preferring a
      single one when several; float64 (or float32) fields named x, y, z(, w) (also qx..qw,
      roll/pitch/yaw for zyx, rx..rz for vector, r11..r33 for a matrix); std_msgs/Float64 fields
      with those names; one float64[N] or float64[] array; one std_msgs/Float64MultiArray.
    Raises LayoutError listing the fields seen when none (or more than one) fits: never a guess.
    """
    fields = [(str(n), str(t)) for n, t in fields]
    if role not in _ROLES:
        raise ValueError("unknown role %r" % role)
    size, names, msg_types, alternatives = _ROLES[role]
    lower = {n.lower(): n for n, _ in fields}
    types = dict(fields)

    def fail(why):
        return LayoutError("cannot map the %s to %s: %s (fields seen: %s)"
                           % (where, _ROLE_WORDS[role], why, _describe_fields(fields)))

    # 1. one sub-message holding x, y, z(, w)
    subs = [n for n, t in fields if t in msg_types]
    if len(subs) == 1:
        return Layout("message", (subs[0],), size, "%s %s" % (types[subs[0]], subs[0]))
    if len(subs) > 1:
        raise fail("%d candidate fields (%s), cannot tell which one" % (len(subs), ", ".join(subs)))
    # 2./3. named scalars, plain or std_msgs/Float64
    for wanted in (names,) + alternatives:
        if all(w in lower for w in wanted):
            actual = tuple(lower[w] for w in wanted)
            kinds = {types[a] for a in actual}
            if kinds <= set(_FLOAT_TYPES):
                return Layout("scalars", actual, size, "%s %s" % ("/".join(sorted(kinds)), ", ".join(actual)))
            if kinds == {_WRAPPED}:
                return Layout("wrapped", actual, size, "%s %s" % (_WRAPPED, ", ".join(actual)))
            raise fail("fields %s have mixed or unsupported types" % ", ".join(actual))
    # 4. one array
    arrays = [n for n, t in fields
              if t in tuple("%s[%d]" % (f, size) for f in _FLOAT_TYPES) + tuple("%s[]" % f for f in _FLOAT_TYPES)]
    if len(arrays) == 1:
        return Layout("array", (arrays[0],), size, "%s %s" % (types[arrays[0]], arrays[0]))
    if len(arrays) > 1:
        raise fail("%d candidate arrays (%s), cannot tell which one" % (len(arrays), ", ".join(arrays)))
    multi = [n for n, t in fields if t == _MULTI]
    if len(multi) == 1:
        return Layout("multiarray", (multi[0],), size, "%s %s" % (_MULTI, multi[0]))
    raise fail("no field or set of fields fits")


# --------------------------------------------------------------------------------------------
# Q4 cases
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RotationCase:
    """One input of a rotation service: ``value`` is a quaternion (x, y, z, w) or 9 matrix
    numbers (row-major); ``pair`` links a q / -q case to its partner's label."""

    category: str
    label: str
    value: Tuple[float, ...]
    pair: str = ""


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


_AXES = (("x", (1.0, 0.0, 0.0)), ("y", (0.0, 1.0, 0.0)), ("z", (0.0, 0.0, 1.0)),
         ("(1,1,0)", (1.0, 1.0, 0.0)), ("(1,1,1)", (1.0, 1.0, 1.0)), ("(-1,2,3)", (-1.0, 2.0, 3.0)))


def _axis_angle_quat(axis, angle):
    k = _unit(axis)
    return tuple(float(v) for v in np.append(k * math.sin(0.5 * angle), math.cos(0.5 * angle)))


def quaternion_cases(seed: int = 0, n_random: int = 40) -> List[RotationCase]:
    """The inputs of quat2zyx and quat2rodrigues, by category (see ROTATION_CATEGORIES).

    identity; ``n_random`` seeded random unit quaternions with w >= 0; q and -q pairs; pitch
    exactly +-90 deg (Z-Y-X, several yaw and roll) and 1e-7, 3e-8, 1e-8 rad from it; rotations of
    1e-9 rad (about several axes, and Z-Y-X angles of 1e-9); half turns about several axes (w = 0);
    quaternions with w < 0; non-unit quaternions (scaled by 2, 0.5, 1e3, 1e-3).
    """
    rng = np.random.default_rng(seed)
    cases = [RotationCase(IDENTITY, "identity", (0.0, 0.0, 0.0, 1.0))]
    for k in range(n_random):
        q = _unit(rng.normal(size=4))
        q = q if q[3] >= 0 else -q
        cases.append(RotationCase(RANDOM, "random %d" % k, tuple(q.tolist())))
    for k in range(6):
        q = _unit(rng.normal(size=4))
        q = q if q[3] >= 0 else -q
        a, b = "pair %d q" % k, "pair %d -q" % k
        cases.append(RotationCase(SIGN, a, tuple(q.tolist()), pair=b))
        cases.append(RotationCase(SIGN, b, tuple((-q).tolist()), pair=a))
    s = math.sqrt(0.5)
    cases.append(RotationCase(GIMBAL, "pitch +90 (0, s, 0, s)", (0.0, s, 0.0, s)))
    cases.append(RotationCase(GIMBAL, "pitch -90 (0, -s, 0, s)", (0.0, -s, 0.0, s)))
    for roll, yaw in ((0.3, -1.2), (1.0, 2.0), (-2.5, 0.7), (0.1, 0.1)):
        for sign in (1, -1):
            q = rotations.zyx_to_quat((roll, sign * _PI / 2, yaw))
            cases.append(RotationCase(GIMBAL, "zyx (%g, %+d deg, %g)" % (roll, 90 * sign, yaw),
                                      tuple(q.tolist())))
    for delta in (1e-7, 3e-8, 1e-8):
        for sign in (1, -1):
            roll, yaw = rng.uniform(-_PI, _PI, size=2)
            q = rotations.zyx_to_quat((roll, sign * (_PI / 2 - delta), yaw))
            cases.append(RotationCase(NEAR_GIMBAL, "pitch %s(90 deg - %g rad)" % ("+" if sign > 0 else "-", delta),
                                      tuple(q.tolist())))
    for name, axis in _AXES:
        cases.append(RotationCase(TINY, "1e-9 rad about %s" % name, _axis_angle_quat(axis, 1e-9)))
    cases.append(RotationCase(TINY, "zyx (1e-9, -2e-9, 3e-9)",
                              tuple(rotations.zyx_to_quat((1e-9, -2e-9, 3e-9)).tolist())))
    for name, axis in _AXES:
        cases.append(RotationCase(HALF_TURN, "pi about %s" % name, _axis_angle_quat(axis, _PI)))
    for k in range(8):
        q = _unit(rng.normal(size=4))
        q = -q if q[3] >= 0 else q
        cases.append(RotationCase(NEGATIVE_W, "w < 0 %d" % k, tuple(q.tolist())))
    cases.append(RotationCase(NEGATIVE_W, "w = -1", (0.0, 0.0, 0.0, -1.0)))
    for scale in (2.0, 0.5, 1e3, 1e-3):
        q = _unit(rng.normal(size=4)) * scale
        cases.append(RotationCase(NON_UNIT, "|q| = %g" % scale, tuple(q.tolist())))
    return cases


def matrix_cases(seed: int = 0, n_random: int = 20) -> List[RotationCase]:
    """The inputs of rotmat2quat (row-major rotation matrices): identity, random, half turns
    (trace -1, where acos-of-trace formulas lose the axis), rotations 1e-7 short of a half turn,
    tiny rotations (1e-9 rad)."""
    rng = np.random.default_rng(seed + 1)

    def case(cat, label, q):
        R = rotations.quat_to_matrix(q)
        return RotationCase(cat, label, tuple(R.ravel().tolist()))

    cases = [case(IDENTITY, "identity", (0.0, 0.0, 0.0, 1.0))]
    for k in range(n_random):
        cases.append(case(RANDOM, "random %d" % k, _unit(rng.normal(size=4))))
    for name, axis in _AXES:
        cases.append(case(HALF_TURN, "pi about %s" % name, _axis_angle_quat(axis, _PI)))
        cases.append(case(HALF_TURN, "pi - 1e-7 about %s" % name, _axis_angle_quat(axis, _PI - 1e-7)))
    for name, axis in _AXES[:3]:
        cases.append(case(TINY, "1e-9 rad about %s" % name, _axis_angle_quat(axis, 1e-9)))
    return cases


# --------------------------------------------------------------------------------------------
# Q4 judging
# --------------------------------------------------------------------------------------------
@dataclass
class Verdict:
    """ok: the answer is right; error: its size (matrix entries, or relative for tiny angles);
    expected: the reference answer (numbers); why: a sentence when not ok; precise: within
    PRECISION_TOL."""

    ok: bool
    error: float
    expected: Tuple[float, ...]
    why: str = ""
    precise: bool = True


def _finite3(answer):
    a = np.asarray(answer, dtype=float)
    return a.shape == (3,) and bool(np.isfinite(a).all())


def _matrix_error(A, B) -> float:
    return float(np.max(np.abs(np.asarray(A) - np.asarray(B))))


def judge_zyx(q, answer, tiny: bool = False) -> Verdict:
    """Is ``answer`` = (x, y, z) right Z-Y-X angles of quaternion ``q``?  See the module doc."""
    expected = tuple(rotations.quat_to_zyx(q).tolist())
    if not _finite3(answer):
        return Verdict(False, math.inf, expected, "the answer is not three finite numbers")
    x, y, z = (float(v) for v in answer)
    err = _matrix_error(rotations.zyx_to_matrix((x, y, z)), rotations.quat_to_matrix(q))
    if abs(x) > _PI + RANGE_SLACK or abs(z) > _PI + RANGE_SLACK or abs(y) > _PI / 2 + RANGE_SLACK:
        return Verdict(False, err, expected,
                       "outside the Z-Y-X ranges (x, z in [-pi, pi], y in [-pi/2, pi/2])")
    if tiny:
        return _judge_tiny((x, y, z), expected)
    if err > ROT_TOL:
        return Verdict(False, err, expected, "R(answer) differs from R(q) by %.3g" % err)
    return Verdict(True, err, expected, precise=err <= PRECISION_TOL)


def _judge_tiny(answer, expected) -> Verdict:
    """A tiny rotation's three numbers, judged by their error relative to the expected ones."""
    size = max(float(np.linalg.norm(expected)), 1e-300)
    rel = float(np.linalg.norm(np.subtract(answer, expected))) / size
    if rel > TINY_REL_TOL:
        return Verdict(False, rel, expected, "relative error %.3g of a tiny rotation" % rel)
    return Verdict(True, rel, expected, precise=rel <= PRECISION_TOL)


def judge_rotvec(q, answer, tiny: bool = False) -> Verdict:
    """Is ``answer`` the rotation vector of ``q`` (exp(v) = R(q), |v| <= pi)?"""
    expected = tuple(rotations.quat_to_rotvec(q).tolist())
    if not _finite3(answer):
        return Verdict(False, math.inf, expected, "the answer is not three finite numbers")
    v = np.asarray(answer, dtype=float)
    theta = float(np.linalg.norm(v))
    err = _matrix_error(rotations.rotvec_to_matrix(v), rotations.quat_to_matrix(q))
    if theta > _PI + RANGE_SLACK:
        return Verdict(False, err, expected, "theta = |v| = %.6g > pi" % theta)
    if tiny:
        return _judge_tiny(v, expected)
    if err > ROT_TOL:
        return Verdict(False, err, expected, "exp(answer) differs from R(q) by %.3g" % err)
    return Verdict(True, err, expected, precise=err <= PRECISION_TOL)


def judge_quat(R, answer, tiny: bool = False) -> Verdict:
    """Is ``answer`` = (x, y, z, w) a unit quaternion of matrix ``R`` (q and -q both right)?"""
    expected = tuple(rotations.matrix_to_quat(R).tolist())
    a = np.asarray(answer, dtype=float)
    if a.shape != (4,) or not np.isfinite(a).all():
        return Verdict(False, math.inf, expected, "the answer is not four finite numbers")
    norm = float(np.linalg.norm(a))
    if abs(norm - 1.0) > UNIT_TOL:
        return Verdict(False, abs(norm - 1.0), expected, "not a unit quaternion (|q| = %.9g)" % norm)
    err = _matrix_error(rotations.quat_to_matrix(a), np.reshape(R, (3, 3)))
    if err > ROT_TOL:
        return Verdict(False, err, expected, "R(answer) differs from R by %.3g" % err)
    return Verdict(True, err, expected, precise=err <= PRECISION_TOL)


def _w_first_inputs(q):
    """The quaternions a node computes with when it reads (x, y, z, w) in another order."""
    x, y, z, w = q
    return (("the quaternion read w-first: its (x, y, z, w) unpacked as (w, x, y, z)", (y, z, w, x)),
            ("the quaternion read w-first: put in the order (w, x, y, z), then unpacked as (x, y, z, w)",
             (w, x, y, z)))


def _try(judge, q, answer, tiny=False):
    try:
        return judge(q, answer, tiny=tiny).ok
    except ValueError:
        return False


def diagnose_zyx(q, answer, error_text: str = "", tiny: bool = False) -> str:
    """The usual mistake a wrong quat2zyx answer matches, or ""."""
    if error_text:
        if "domain" in error_text:
            return "asin of an argument past +-1 (clamp 2(wy - xz) to [-1, 1]; better: no asin at all)"
        return ""
    if not _finite3(answer):
        near_lock = abs(rotations.quat_to_zyx(q)[1]) > _PI / 2 - 1e-6
        if near_lock:
            return "non-finite angles at gimbal lock (asin past +-1 or a division by cos(pitch))"
        return ""
    a = np.asarray(answer, dtype=float)
    if _try(judge_zyx, q, np.radians(a), tiny):
        return "degrees returned where radians are expected"
    if _try(judge_zyx, q, a[::-1], tiny):
        return "angles returned in the order (z, y, x) instead of (x, y, z)"
    for text, qq in _w_first_inputs(q):
        if _try(judge_zyx, qq, a, tiny):
            return text
    x, y, z, w = q
    if _try(judge_zyx, (-x, -y, -z, w), a, tiny):
        return "the inverse rotation (conjugate quaternion or transposed matrix)"
    if abs(rotations.quat_to_zyx(q)[1]) > _PI / 2 - 1e-6:
        return "wrong angles at gimbal lock (only z - x or z + x is defined there; set x = 0)"
    return ""


def diagnose_rotvec(q, answer, error_text: str = "", tiny: bool = False) -> str:
    """The usual mistake a wrong quat2rodrigues answer matches, or ""."""
    if error_text:
        if "domain" in error_text:
            return "acos of an argument past +-1 (|w| > 1 from rounding: normalise or clamp)"
        if "division" in error_text or "zero" in error_text:
            return "a division by sin(theta/2) ~ 0 for a (near) zero rotation"
        return ""
    if not _finite3(answer):
        return "non-finite answer (a division by sqrt(1 - w^2) ~ 0 for a tiny or zero rotation?)"
    v = np.asarray(answer, dtype=float)
    theta = float(np.linalg.norm(v))
    R = rotations.quat_to_matrix(q)
    if theta > _PI + RANGE_SLACK and _matrix_error(rotations.rotvec_to_matrix(v), R) <= ROT_TOL:
        return ("theta = 2 acos(w) with w < 0 gives theta > pi: make w >= 0 first "
                "(q and -q are the same rotation)")
    expected = rotations.quat_to_rotvec(q)
    if theta == 0.0 and float(np.linalg.norm(expected)) > 0.0:
        return "a tiny rotation returned as zero (theta from acos(w) loses it; use atan2(|v|, w))"
    if tiny and float(np.linalg.norm(v - expected)) > TINY_REL_TOL * float(np.linalg.norm(expected)) \
            and _try(judge_rotvec, q, v):
        return "a tiny rotation computed inaccurately (theta = 2 acos(w) loses it; use atan2(|v|, w))"
    if _try(judge_rotvec, q, np.radians(v), tiny):
        return "degrees returned where radians are expected"
    for text, qq in _w_first_inputs(q):
        if _try(judge_rotvec, qq, v, tiny):
            return text
    if _try(judge_rotvec, q, v * 2.0, tiny) or _try(judge_rotvec, q, v * 0.5, tiny):
        return "theta or theta/2 mixed up (the vector is twice or half as long)"
    if _try(judge_rotvec, q, -v, tiny):
        return "the inverse rotation (conjugate quaternion or transposed matrix)"
    return ""


def _judge_and_diagnose(service: str):
    if service == "quat2zyx":
        return judge_zyx, diagnose_zyx
    if service == "quat2rodrigues":
        return judge_rotvec, diagnose_rotvec
    if service == "rotmat2quat":
        return judge_quat, (lambda R, a, e="", tiny=False: "")
    raise ValueError("unknown service %r" % service)


def _cases(n):
    return "case" if n == 1 else "cases"


def grade_rotation_service(service: str, part: str, cases: Sequence[RotationCase],
                           answers: Sequence) -> List[Check]:
    """One Check per category of ``cases`` (in ROTATION_CATEGORIES order).

    service: "quat2zyx", "quat2rodrigues" or "rotmat2quat".  answers[k]: the numbers returned
    for cases[k], or a str saying why there is none ("service error: ...", "timeout after 2 s").
    A category fails when any case fails; NON_UNIT failures are advice; answers right but less
    precise than PRECISION_TOL make the category ADVICE.  The diagnosis is the mistake most
    failing cases of the category match.
    """
    judge, diagnose = _judge_and_diagnose(service)
    checks = []
    order = [c for c in ROTATION_CATEGORIES if any(k.category == c for k in cases)]
    labels = {k.label: i for i, k in enumerate(cases)}
    for cat in order:
        idx = [i for i, k in enumerate(cases) if k.category == cat]
        failures: List[Failure] = []
        imprecise = []
        worst = 0.0
        votes = {}
        for i in idx:
            case, answer = cases[i], answers[i]
            given = format_numbers(case.value)
            if isinstance(answer, str):
                expected = judge(case.value, (0.0,) * (4 if service == "rotmat2quat" else 3)).expected
                note = diagnose(case.value, None, answer)
                failures.append(Failure(case.label, given, answer, format_numbers(expected), "no answer", note))
                votes[note] = votes.get(note, 0) + 1
                worst = math.inf
                continue
            v = judge(case.value, answer, tiny=(cat == TINY))
            worst = max(worst, v.error)
            note = ""
            if v.ok and case.pair and service != "rotmat2quat":
                other = answers[labels[case.pair]]
                if not isinstance(other, str) and _finite3(other):
                    diff = float(np.max(np.abs(np.subtract(answer, other))))
                    angle = abs(rotations.quat_to_zyx(case.value)[1]) if service == "quat2zyx" else 0.0
                    half = service == "quat2rodrigues" and abs(float(np.linalg.norm(answer)) - _PI) < 1e-9
                    if diff > 1e-6 and angle < _PI / 2 - 1e-6 and not half:
                        v = Verdict(False, diff, v.expected, "q and -q give different answers (by %.3g)" % diff)
            if not v.ok:
                note = diagnose(case.value, answer, tiny=(cat == TINY))
                failures.append(Failure(case.label, given, format_numbers(answer), format_numbers(v.expected),
                                        v.why, note))
                votes[note] = votes.get(note, 0) + 1
            elif not v.precise:
                imprecise.append((case.label, v.error))
        n = len(idx)
        diagnosis = ""
        named = {k: c for k, c in votes.items() if k}
        if named:
            diagnosis = max(named, key=lambda k: (named[k], k))
        if failures:
            status = ADVICE if cat in ADVICE_CATEGORIES else FAIL
            summary = "%d of %d %s wrong" % (len(failures), n, _cases(n))
            if cat in ADVICE_CATEGORIES:
                summary += " (advice only: the coursework does not ask for non-unit input)"
        elif imprecise:
            status = ADVICE
            label, err = max(imprecise, key=lambda t: t[1])
            summary = ("%d %s right, %d less precise than %.0e (worst %.3g at %s)"
                       % (n, _cases(n), len(imprecise), PRECISION_TOL, err, label))
            if cat in (GIMBAL, NEAR_GIMBAL):
                diagnosis = "precision lost next to gimbal lock (asin is ill-conditioned near +-1; use atan2)"
        else:
            status = PASS
            summary = "%d %s right (worst error %.2g)" % (n, _cases(n), worst)
        checks.append(Check(part, cat, status, summary, failures, diagnosis, cases=n))
    return checks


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

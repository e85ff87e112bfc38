"""Q4, the rotation services: the cases asked, what a right answer is, the usual mistakes.

Quaternions ``(x, y, z, w)``, radians (see :mod:`cw1.rotations`):

* ``quat2zyx``: the answer ``(x, y, z)`` must satisfy ``Rz(z) Ry(y) Rx(x) = R(q)`` within
  ``ROT_TOL`` (largest matrix entry difference) with ``x, z`` in [-pi, pi] and ``y`` in
  [-pi/2, pi/2] (the response layout's range slack allowed for rounding: ``RANGE_SLACK``,
  1e-9, for float64 fields; two float32 ulps at pi for float32 fields).
* ``quat2rodrigues``: the rotation vector ``v`` must satisfy ``exp(v) = R(q)`` within ``ROT_TOL``
  and ``|v| <= pi`` (so q and -q give the same vector).
* ``rotmat2quat``: the quaternion must be unit within ``UNIT_TOL`` and give the matrix back;
  q and -q are both right.
* Every answer is judged against the input as the node received it
  (:meth:`cw1.checking.Layout.delivered`: a float32 request rounds it).
* An answer within ``ROT_TOL`` but farther than the precision tolerance from exact
  (``PRECISION_TOL`` for float64 responses, ``ROT_TOL`` for float32 ones) is advice
  (precision lost, typically ``asin`` next to gimbal lock).
* Tiny rotations (1e-9 rad, category ``tiny angles``) are judged relative to their size, since a
  matrix error of 1e-9 passes ``ROT_TOL`` whatever the answer (see :func:`judge_tiny`): an answer
  of the wrong size or direction (half the vector, twice it, the quaternion's (x, y, z), a wrong
  sign or axis) or not finite FAILs; a zero answer (the rotation lost, as ``2 acos(w)`` gives) or
  one off by more than ``TINY_REL_TOL`` relative is ADVICE.
* A category is FAIL when any case fails, else ADVICE when any case is advice, else PASS;
  failures of ``non-unit input`` are advice (the coursework does not ask for it).

Likely causes (:func:`causes_zyx`, :func:`causes_rotvec`, :func:`causes_quat`) are tested one
by one on each failing answer: each is a mistake whose answer the failing one equals (degrees,
(z, y, x) order, an X-Y-Z decomposition, the inverse rotation, a lost quadrant, a quaternion
read w-first, the classical Rodrigues parameters, the quaternion's (x, y, z), ...).  A category
names a cause only when it explains more than half of its failing cases, and w-first only when
the request's layout is ``ordered`` (an array: the order of the numbers is a convention), never
for a node that reads fields by name.

Every failing category has a cause: when no usual mistake explains its cases,
:func:`describe_failures` says what the answers are, as a change of the right ones (NaN at the
identity, the conjugate, (w, x, y, z) order, one answer for every input, the right angle about
a wrong axis, no answer within the timeout, ...), or else gives an example in numbers.

:func:`classify_service` tells which Q4 service an advertised service is from what its request
and response map onto.
"""
from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from cw1 import rotations
from .layout import Layout, LayoutError, map_layout
from .results import ADVICE, FAIL, PASS, Check, Failure, format_numbers
from .tolerances import (PRECISION_TOL, RANGE_SLACK, ROT_TOL, TINY_DIRECTION_TOL, TINY_LOST_RATIO,
                         TINY_REL_TOL, TINY_SIZE_RANGE, UNIT_TOL)

__all__ = [
    "IDENTITY", "RANDOM", "SIGN", "GIMBAL", "NEAR_GIMBAL", "TINY", "HALF_TURN", "NEGATIVE_W",
    "NON_UNIT", "ROTATION_CATEGORIES", "ADVICE_CATEGORIES", "Q4_SERVICES",
    "RotationCase", "quaternion_cases", "matrix_cases", "Verdict",
    "judge_zyx", "judge_rotvec", "judge_quat", "judge_tiny",
    "causes_zyx", "causes_rotvec", "causes_quat", "diagnose_zyx", "diagnose_rotvec",
    "describe_failures", "case_features", "SERVICE_ERROR_WORDS", "HANGS",
    "grade_rotation_service", "classify_service",
]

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
#: The three services (the ``kind`` of :func:`classify_service` and :func:`grade_rotation_service`).
Q4_SERVICES = ("quat2zyx", "quat2rodrigues", "rotmat2quat")

_PI = math.pi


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
    quaternions with w < 0; non-unit quaternions, scaled by 2, 0.5, 1e3 and 1e-3, each once with
    w > 0 and once with w < 0 (so that a w < 0 mistake does not fail every non-unit case).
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
    for sign, word in ((1.0, "w > 0"), (-1.0, "w < 0")):
        for scale in (2.0, 0.5, 1e3, 1e-3):
            q = _unit(rng.normal(size=4))
            q = q if q[3] * sign > 0 else -q
            cases.append(RotationCase(NON_UNIT, "|q| = %g, %s" % (scale, word), tuple((q * scale).tolist())))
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
    """The judgement of one answer.

    ok: the answer is right (possibly with advice); error: its size (largest matrix entry
    difference, or the relative error for tiny angles); expected: the reference answer
    (numbers); why: a sentence when not ok; precise: within the precision tolerance; advice: a
    sentence when the answer is right but worth a remark ("" otherwise), e.g. a tiny rotation
    returned as zero.
    """

    ok: bool
    error: float
    expected: Tuple[float, ...]
    why: str = ""
    precise: bool = True
    advice: str = ""


def _finite3(answer):
    try:
        a = np.asarray(answer, dtype=float)
    except (TypeError, ValueError):
        return False
    return a.shape == (3,) and bool(np.isfinite(a).all())


def _matrix_error(A, B) -> float:
    return float(np.max(np.abs(np.asarray(A) - np.asarray(B))))


_TINY_LOST = {
    "zyx": "a tiny rotation returned as zero angles (a threshold or a rounded intermediate drops "
           "a 1e-9 rad rotation; the atan2 formulas keep it)",
    "rotvec": "a tiny rotation returned as zero: theta from acos(w) loses it; use atan2(|v|, w)",
}
_TINY_IMPRECISE = {
    "zyx": "a tiny rotation's angles computed imprecisely (more than %g relative error; the "
           "atan2 formulas are exact to rounding)" % TINY_REL_TOL,
    "rotvec": "a tiny rotation computed imprecisely (more than %g relative error): theta = "
              "2 acos(w) loses digits near w = 1; use 2 atan2(|v|, w)" % TINY_REL_TOL,
}


def judge_tiny(answer, expected, precision: float = PRECISION_TOL, what: str = "rotvec") -> Verdict:
    """A tiny rotation's three numbers (rotation vector, or Z-Y-X angles, which are the rotation
    vector to first order) judged relative to the expected ones (the answer's matrix is taken to
    be within ROT_TOL: the caller checks that first).

    The rule, with e = expected, a = answer:

    * |a| <= TINY_LOST_RATIO |e| (zero included): ADVICE, the rotation was lost;
    * the angle between a and e > TINY_DIRECTION_TOL (1e-2 rad), or |a| / |e| outside
      TINY_SIZE_RANGE (0.9 .. 1.1): FAIL (half the vector, twice it, a wrong sign or axis);
    * |a - e| / |e| > TINY_REL_TOL: ADVICE, imprecise;
    * |a - e| / |e| > ``precision``: ADVICE, less precise than that;
    * else PASS.

    what: "rotvec" or "zyx" (chooses the advice's words).
    """
    e = np.asarray(expected, dtype=float)
    a = np.asarray(answer, dtype=float)
    size = max(float(np.linalg.norm(e)), 1e-300)
    na = float(np.linalg.norm(a))
    rel = float(np.linalg.norm(a - e)) / size
    exp = tuple(e.tolist())
    if na <= TINY_LOST_RATIO * size:
        return Verdict(True, rel, exp, precise=False, advice=_TINY_LOST[what])
    ratio = na / size
    cosang = max(-1.0, min(1.0, float(np.dot(a, e)) / (na * size)))
    angle = math.acos(cosang) if abs(cosang) < 0.99 else math.atan2(
        float(np.linalg.norm(np.cross(a, e))), float(np.dot(a, e)))
    if angle > TINY_DIRECTION_TOL:
        return Verdict(False, rel, exp, "a tiny rotation in the wrong direction (off by %.3g rad)" % angle)
    if not TINY_SIZE_RANGE[0] <= ratio <= TINY_SIZE_RANGE[1]:
        return Verdict(False, rel, exp, "a tiny rotation of the wrong size (%.3g times the exact one)" % ratio)
    if rel > TINY_REL_TOL:
        return Verdict(True, rel, exp, precise=False, advice=_TINY_IMPRECISE[what])
    return Verdict(True, rel, exp, precise=rel <= precision)


def judge_zyx(q, answer, tiny: bool = False, slack: float = RANGE_SLACK,
              precision: float = PRECISION_TOL) -> Verdict:
    """Is ``answer`` = (x, y, z) [rad] right Z-Y-X angles of quaternion ``q`` (x, y, z, w)?

    Right: Rz(z) Ry(y) Rx(x) = R(q) within ROT_TOL, x and z in [-pi, pi] and y in [-pi/2, pi/2]
    (``slack`` [rad] allowed beyond them); precise when the matrix error is <= ``precision``.
    tiny: the case is a tiny rotation, judged by :func:`judge_tiny` once the matrix is right.
    """
    expected = tuple(rotations.quat_to_zyx(q).tolist())
    if not _finite3(answer):
        return Verdict(False, math.inf, expected, "the answer is not three finite numbers")
    x, y, z = (float(v) for v in answer)
    err = _matrix_error(rotations.zyx_to_matrix((x, y, z)), rotations.quat_to_matrix(q))
    if abs(x) > _PI + slack or abs(z) > _PI + slack or abs(y) > _PI / 2 + slack:
        return Verdict(False, err, expected,
                       "outside the Z-Y-X ranges (x, z in [-pi, pi], y in [-pi/2, pi/2])")
    if err > ROT_TOL:
        return Verdict(False, err, expected, "R(answer) differs from R(q) by %.3g" % err)
    if tiny:
        return judge_tiny((x, y, z), expected, precision, "zyx")
    return Verdict(True, err, expected, precise=err <= precision)


def judge_rotvec(q, answer, tiny: bool = False, slack: float = RANGE_SLACK,
                 precision: float = PRECISION_TOL) -> Verdict:
    """Is ``answer`` the rotation vector theta * k [rad] of ``q`` (x, y, z, w)?

    Right: exp(v) = R(q) within ROT_TOL and |v| <= pi (+ ``slack``); precise when the matrix
    error is <= ``precision``.  tiny: judged by :func:`judge_tiny` once the matrix is right.
    """
    expected = tuple(rotations.quat_to_rotvec(q).tolist())
    if not _finite3(answer):
        return Verdict(False, math.inf, expected, "the answer is not three finite numbers")
    v = np.asarray(answer, dtype=float)
    theta = float(np.linalg.norm(v))
    err = _matrix_error(rotations.rotvec_to_matrix(v), rotations.quat_to_matrix(q))
    if theta > _PI + slack:
        return Verdict(False, err, expected, "theta = |v| = %.6g > pi" % theta)
    if err > ROT_TOL:
        return Verdict(False, err, expected, "exp(answer) differs from R(q) by %.3g" % err)
    if tiny:
        return judge_tiny(v, expected, precision, "rotvec")
    return Verdict(True, err, expected, precise=err <= precision)


def judge_quat(R, answer, tiny: bool = False, slack: float = RANGE_SLACK,
               precision: float = PRECISION_TOL) -> Verdict:
    """Is ``answer`` = (x, y, z, w) a unit quaternion of matrix ``R`` (9 numbers row-major, or
    3x3)?  q and -q are both right; unit within UNIT_TOL; R(answer) = R within ROT_TOL, precise
    within ``precision``.  (``tiny`` and ``slack`` are accepted for a uniform call; unused.)"""
    expected = tuple(rotations.matrix_to_quat(R).tolist())
    try:
        a = np.asarray(answer, dtype=float)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (4,) or not np.isfinite(a).all():
        return Verdict(False, math.inf, expected, "the answer is not four finite numbers")
    norm = float(np.linalg.norm(a))
    if abs(norm - 1.0) > UNIT_TOL:
        return Verdict(False, abs(norm - 1.0), expected, "not a unit quaternion (|q| = %.9g)" % norm)
    err = _matrix_error(rotations.quat_to_matrix(a), np.reshape(R, (3, 3)))
    if err > ROT_TOL:
        return Verdict(False, err, expected, "R(answer) differs from R by %.3g" % err)
    return Verdict(True, err, expected, precise=err <= precision)


# --------------------------------------------------------------------------------------------
# Q4 causes
# --------------------------------------------------------------------------------------------
W_FIRST = "the quaternion read w-first: its (x, y, z, w) unpacked as (w, x, y, z)"
W_FIRST_2 = "the quaternion read w-first: put in the order (w, x, y, z), then unpacked as (x, y, z, w)"
DEGREES = "degrees returned where radians are expected"
INVERSE = "the inverse rotation (conjugate quaternion or transposed matrix)"
ZYX_ORDER = "angles returned in the order (z, y, x) instead of (x, y, z)"
XYZ = ("an X-Y-Z decomposition R = Rx(x) Ry(y) Rz(z), not the Z-Y-X one asked, "
       "R = Rz(z) Ry(y) Rx(x)")
QUADRANT = ("an angle taken with asin, atan(a/b) or a division by cos(pitch) loses its quadrant: "
            "use atan2(r32, r33) and atan2(r21, r11)")
OUT_OF_RANGE = ("the right rotation with angles outside the Z-Y-X ranges (the other solution "
                "(x + pi, pi - y, z + pi)?): keep y in [-pi/2, pi/2], x and z in [-pi, pi]")
GIMBAL_WRONG = "wrong angles at gimbal lock (only z - x or z + x is defined there; set x = 0)"
GIMBAL_NONFINITE = "non-finite angles at gimbal lock (asin past +-1 or a division by cos(pitch))"
ASIN_DOMAIN = "asin of an argument past +-1 (clamp 2(wy - xz) to [-1, 1]; better: no asin at all)"
ACOS_DOMAIN = "acos of an argument past +-1 (|w| > 1 from rounding: normalise or clamp)"
DIVISION = "a division by sin(theta/2) ~ 0 for a (near) zero rotation"
ROTVEC_NONFINITE = "non-finite answer (a division by sqrt(1 - w^2) ~ 0 for a tiny or zero rotation?)"
THETA_PAST_PI = ("theta = 2 acos(w) with w < 0 gives theta > pi: make w >= 0 first "
                 "(q and -q are the same rotation)")
GIBBS = "the classical Rodrigues parameters tan(theta/2)·u, not the rotation vector theta·u"
VECTOR_PART = "the quaternion's (x, y, z) = sin(theta/2)·u, not the rotation vector theta·u"
AXIS_ONLY = "the unit axis u alone (theta lost), not the rotation vector theta·u"
HALF_OR_TWICE = "theta or theta/2 mixed up (the vector is twice or half as long)"
QUAT_W_FIRST = "the quaternion returned w-first (w, x, y, z) instead of (x, y, z, w)"
QUAT_NOT_UNIT = "the quaternion not normalised (|q| != 1)"
QUAT_INVERSE = "the inverse rotation (the matrix read column-major, or transposed)"


def _w_first_inputs(q):
    """The quaternions a node computes with when it reads (x, y, z, w) in another order."""
    x, y, z, w = q
    return ((W_FIRST, (y, z, w, x)), (W_FIRST_2, (w, x, y, z)))


def _try(judge, q, answer, tiny=False, slack=RANGE_SLACK):
    try:
        return judge(q, answer, tiny=tiny, slack=slack).ok
    except ValueError:
        return False


def _angle_options(t):
    """The values an angle t takes when its quadrant is lost (atan of a ratio: t +- pi; asin of
    its sine: +-pi - t; acos of its cosine: -t)."""
    return (t + _PI, t - _PI, _PI - t, -_PI - t, -t)


def _quadrant_fixes(a):
    x, y, z = a
    for xx in (x,) + _angle_options(x):
        for zz in (z,) + _angle_options(z):
            if xx != x or zz != z:
                yield (xx, y, zz)
    for yy in (_PI - y, -_PI - y):
        yield (x, yy, z)


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def causes_zyx(q, answer, error_text: str = "", tiny: bool = False, ordered: bool = True,
               slack: float = RANGE_SLACK) -> List[str]:
    """Every usual mistake a wrong quat2zyx answer equals, most specific first ([] if none).

    q: the quaternion (x, y, z, w) the node received; answer: its three numbers, or None when
    it gave none (then ``error_text`` says why: a service error's text).  ordered: the request
    layout is an array (see :attr:`cw1.checking.Layout.ordered`); False leaves out w-first.
    Each cause is tested by undoing the mistake and judging the result (or, for an X-Y-Z
    decomposition, by composing the matrix the other way round).
    """
    near_lock = abs(rotations.quat_to_zyx(q)[1]) > _PI / 2 - 1e-6
    if error_text:
        if "domain" in error_text:
            return [ASIN_DOMAIN]
        if near_lock and ("division" in error_text or "zero" in error_text):
            return [GIMBAL_NONFINITE]
        return []
    if not _finite3(answer):
        return [GIMBAL_NONFINITE] if near_lock else []
    a = np.asarray(answer, dtype=float)
    out = []
    R = rotations.quat_to_matrix(q)
    if _matrix_error(rotations.zyx_to_matrix(a), R) <= ROT_TOL:
        out.append(OUT_OF_RANGE)
    if _try(judge_zyx, q, np.radians(a), tiny, slack):
        out.append(DEGREES)
    if _try(judge_zyx, q, a[::-1], tiny, slack):
        out.append(ZYX_ORDER)
    if _matrix_error(_rx(a[0]) @ _ry(a[1]) @ _rz(a[2]), R) <= ROT_TOL:
        out.append(XYZ)
    if ordered:
        for text, qq in _w_first_inputs(q):
            if _try(judge_zyx, qq, a, tiny, slack):
                out.append(text)
                break
    x, y, z, w = q
    if _try(judge_zyx, (-x, -y, -z, w), a, tiny, slack):
        out.append(INVERSE)
    if any(_try(judge_zyx, q, fix, tiny, slack) for fix in _quadrant_fixes(a)):
        out.append(QUADRANT)
    if near_lock and not out:
        expected_pitch = rotations.quat_to_zyx(q)[1]
        if abs(a[1] - expected_pitch) < 1e-4:
            out.append(GIMBAL_WRONG)
    return out


def _close(a, b, tiny=False) -> bool:
    """Two answers equal within what the judges accept (relative 1e-3 for tiny rotations)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if not np.isfinite(b).all():
        return False
    gap = float(np.max(np.abs(a - b)))
    if tiny:
        return gap <= 1e-3 * float(np.max(np.abs(b)))
    return gap <= 1e-6 * max(1.0, float(np.max(np.abs(b))))


def causes_rotvec(q, answer, error_text: str = "", tiny: bool = False, ordered: bool = True,
                  slack: float = RANGE_SLACK) -> List[str]:
    """Every usual mistake a wrong quat2rodrigues answer equals, most specific first ([] if none).

    Arguments as :func:`causes_zyx`.  Besides the mistakes undone and judged (degrees, w-first,
    theta/2 or 2 theta, the inverse), the answer is compared with what the other vectors of the
    quaternion q = (sin(theta/2) u, cos(theta/2)) are: its (x, y, z) = sin(theta/2)·u, the
    classical Rodrigues parameters (x, y, z) / w = tan(theta/2)·u, the unit axis u (for q and for
    -q).
    """
    if error_text:
        if "domain" in error_text:
            return [ACOS_DOMAIN]
        if "division" in error_text or "zero" in error_text:
            return [DIVISION]
        return []
    if not _finite3(answer):
        return [ROTVEC_NONFINITE]
    v = np.asarray(answer, dtype=float)
    theta = float(np.linalg.norm(v))
    R = rotations.quat_to_matrix(q)
    out = []
    if theta > _PI + slack and _matrix_error(rotations.rotvec_to_matrix(v), R) <= ROT_TOL:
        out.append(THETA_PAST_PI)
    if _try(judge_rotvec, q, np.radians(v), tiny, slack):
        out.append(DEGREES)
    if ordered:
        for text, qq in _w_first_inputs(q):
            if _try(judge_rotvec, qq, v, tiny, slack):
                out.append(text)
                break
    qu = np.asarray(q, dtype=float) / float(np.linalg.norm(q))
    xyz, w = qu[:3], float(qu[3])
    if _close(v, xyz, tiny) or _close(v, -xyz, tiny):
        out.append(VECTOR_PART)
    if w != 0.0 and _close(v, xyz / w, tiny):
        out.append(GIBBS)
    nx = float(np.linalg.norm(xyz))
    if nx > 0.0 and not tiny and (_close(v, xyz / nx) or _close(v, -xyz / nx)):
        out.append(AXIS_ONLY)
    if _try(judge_rotvec, q, v * 2.0, tiny, slack) or _try(judge_rotvec, q, v * 0.5, tiny, slack):
        out.append(HALF_OR_TWICE)
    if _try(judge_rotvec, q, -v, tiny, slack):
        out.append(INVERSE)
    return out


def causes_quat(R, answer, error_text: str = "", tiny: bool = False, ordered: bool = True,
                slack: float = RANGE_SLACK) -> List[str]:
    """Every usual mistake a wrong rotmat2quat answer equals ([] if none): w-first (when the
    response layout is ordered), not normalised, the inverse rotation."""
    if error_text or not isinstance(answer, (tuple, list, np.ndarray)):
        return []
    try:
        a = np.asarray(answer, dtype=float)
    except (TypeError, ValueError):
        return []
    if a.shape != (4,) or not np.isfinite(a).all():
        return []
    out = []
    if ordered and _try(judge_quat, R, np.roll(a, -1)):
        out.append(QUAT_W_FIRST)
    n = float(np.linalg.norm(a))
    if n > 0 and abs(n - 1.0) > UNIT_TOL and _try(judge_quat, R, a / n):
        out.append(QUAT_NOT_UNIT)
    if _try(judge_quat, R, a * np.array([-1.0, -1.0, -1.0, 1.0])):
        out.append(QUAT_INVERSE)
    return out


# --------------------------------------------------------------------------------------------
# what the answers are, when no usual mistake explains them
# --------------------------------------------------------------------------------------------
#: The words of a description of service errors (the ROS side puts the handler's traceback in
#: its place when it has one).
SERVICE_ERROR_WORDS = "the service answers with an error"
HANGS = "the service hangs"
_PAIR_WHY = "q and -q give different answers"
_COMPONENTS = {"quat2zyx": ("x", "y", "z"), "quat2rodrigues": ("x", "y", "z"), "rotmat2quat": ("x", "y", "z", "w")}
_NO_ANSWER = re.compile(r"no answer within ([0-9.eE+-]+) s")


def _input_quat(service, value):
    """The unit quaternion (x, y, z, w), w >= 0, of a case's input (a quaternion or 9 numbers)."""
    if service == "rotmat2quat":
        q = np.asarray(rotations.matrix_to_quat(np.reshape(value, (3, 3))), dtype=float)
    else:
        q = np.asarray(value, dtype=float)
        q = q / float(np.linalg.norm(q))
    return q if q[3] >= 0 else -q


def _expected_answer(service, value):
    """The canonical right answer of a case (Z-Y-X angles, rotation vector, or (x, y, z, w) with
    w >= 0) [rad]."""
    if service == "quat2zyx":
        return np.asarray(rotations.quat_to_zyx(value), dtype=float)
    if service == "quat2rodrigues":
        return np.asarray(rotations.quat_to_rotvec(value), dtype=float)
    return _input_quat(service, value)


def _answer_quat(service, a) -> Optional[np.ndarray]:
    """The rotation an answer stands for, as a unit quaternion with w >= 0 (None when it stands
    for none: a zero quaternion)."""
    try:
        if service == "quat2zyx":
            q = np.asarray(rotations.zyx_to_quat(a), dtype=float)
        elif service == "quat2rodrigues":
            q = np.asarray(rotations.rotvec_to_quat(a), dtype=float)
        else:
            n = float(np.linalg.norm(a))
            if n == 0.0:
                return None
            q = np.asarray(a, dtype=float) / n
    except ValueError:
        return None
    return q if q[3] >= 0 else -q


def _angle_axis(q):
    """(theta in [0, pi], unit axis or None at theta = 0) of a unit quaternion with w >= 0."""
    s = float(np.linalg.norm(q[:3]))
    theta = 2.0 * math.atan2(s, float(q[3]))
    return theta, (q[:3] / s if s > 0.0 else None)


def _where_not_finite(service, value, word) -> str:
    """Where a non-finite answer was given, and why a formula is 0/0 there."""
    theta, _ = _angle_axis(_input_quat(service, value))
    if theta == 0.0:
        return "%s at the identity, where the axis is 0/0" % word
    if theta < 1e-6:
        return "%s for rotations of %s rad, where the axis is 0/0 in floating point" % (word, "%.1g" % theta)
    if theta > _PI - 1e-6:
        return ("%s at half turns (theta = pi), where sin(theta) = 0 and the axis cannot come from the "
                "skew part of the matrix" % word)
    if service == "quat2zyx" and abs(rotations.quat_to_zyx(value)[1]) > _PI / 2 - 1e-6:
        return "%s at gimbal lock (pitch +-90 deg), where cos(pitch) = 0" % word
    return "%s for ordinary rotations (e.g. the input %s)" % (word, format_numbers(value))


def _signed_permutations(n):
    """Every (order, signs) of n components but the identity, fewest changes first:
    (orders (P, n) int, signs (P, n))."""
    out = []
    for perm in itertools.permutations(range(n)):
        for signs in itertools.product((1.0, -1.0), repeat=n):
            if perm == tuple(range(n)) and all(s > 0 for s in signs):
                continue
            moved = sum(p != k for k, p in enumerate(perm)) + sum(s < 0 for s in signs)
            out.append((moved, perm, signs))
    out.sort(key=lambda t: t[0])
    return np.array([p for _, p, _ in out], dtype=int), np.array([s for _, _, s in out])


_PERMS = {3: _signed_permutations(3), 4: _signed_permutations(4)}


def _permutation_words(service, perm, signs) -> str:
    names = _COMPONENTS[service]
    if service == "rotmat2quat" and signs[-1] < 0:
        signs = -np.asarray(signs)          # q and -q: one quaternion, named with w's sign kept
    shown = "(%s)" % ", ".join(("-" if s < 0 else "") + names[p] for p, s in zip(perm, signs))
    right = "(%s)" % ", ".join(names)
    if service == "rotmat2quat" and perm == (0, 1, 2, 3) and list(signs) == [-1, -1, -1, 1]:
        return "the conjugate %s: the inverse rotation, the matrix transposed" % shown
    if service == "quat2rodrigues" and perm == (0, 1, 2) and all(s < 0 for s in signs):
        return "the right vector negated %s: the inverse rotation, the matrix transposed" % shown
    if all(s > 0 for s in signs):
        if service == "rotmat2quat" and perm == (3, 0, 1, 2):
            return "the right quaternion in (w, x, y, z) order, where (x, y, z, w) is asked"
        return "the right numbers in the order %s, where %s is asked" % (shown, right)
    if perm == tuple(range(len(names))):
        flipped = [names[k] for k, s in enumerate(signs) if s < 0]
        return "the right numbers with the wrong sign of %s: %s" % (" and ".join(flipped), shown)
    return "the right numbers rearranged and negated: %s, where %s is asked" % (shown, right)


def _case_features(service, value, answer, why="") -> List[str]:
    """What one wrong answer is, as changes of the right one, most specific first ([] when it is
    none of them).  answer: the numbers returned (finite or not)."""
    try:
        a = np.asarray(answer, dtype=float).ravel()
    except (TypeError, ValueError):
        return ["answers that are not numbers"]
    if a.size != len(_COMPONENTS[service]):
        return ["%d numbers where %d are asked" % (a.size, len(_COMPONENTS[service]))]
    if not np.isfinite(a).all():
        return [_where_not_finite(service, value, "NaN" if np.isnan(a).any() else "inf")]
    if why.startswith(_PAIR_WHY):
        return ["q and -q (one rotation) get different answers"]
    e = _expected_answer(service, value)
    tiny = float(np.max(np.abs(e))) < 1e-6
    out = []
    refs = (e, -e) if service == "rotmat2quat" else (e,)
    orders, signs = _PERMS[len(e)]
    scale = max(1.0, float(np.max(np.abs(e)))) * 1e-6 if not tiny else 1e-3 * float(np.max(np.abs(e)))
    hit = np.zeros(len(orders), dtype=bool)
    for ref in refs:
        hit |= np.max(np.abs(ref[orders] * signs - a), axis=1) <= scale
    out += [_permutation_words(service, tuple(orders[k].tolist()), signs[k]) for k in np.nonzero(hit)[0]]
    for ref in refs:
        size = float(np.dot(ref, ref))
        if size > 0.0:
            k = float(np.dot(a, ref)) / size
            if k > 0 and abs(k - 1.0) > 1e-6 and _close(a, k * ref, tiny):
                out.append("the right %s times %s" % ("quaternion" if service == "rotmat2quat" else "numbers",
                                                    "%.3g" % k))
                break
    qa = _answer_quat(service, a)
    if qa is not None and not tiny:
        qe = _input_quat(service, value)
        ta, ua = _angle_axis(qa)
        te, ue = _angle_axis(qe)
        if ua is not None and ue is not None and te > 1e-6:
            same_angle = abs(ta - te) <= 1e-6
            same_line = float(np.linalg.norm(np.cross(ua, ue))) <= 1e-6
            if same_angle and not same_line:
                out.append("the right angle but the wrong axis")
            elif same_line and not same_angle:
                out.append("the right axis but the wrong angle")
    return out


def _no_answer_words(text: str, timeout_text: str = "") -> str:
    """What an answer that is not numbers says: a hang (with its timeout: from the text, or
    ``timeout_text``, the service's first "no answer within T s"), an error, a failed call."""
    m = _NO_ANSWER.search(text) or _NO_ANSWER.search(timeout_text)
    if m and (text.startswith(("no answer", "not asked"))):
        return "no answer within %s s: %s" % (m.group(1), HANGS)
    if text.startswith("not asked"):
        return "no answer to the calls before: %s" % HANGS
    if text.startswith("service error"):
        return "%s: %s" % (SERVICE_ERROR_WORDS, text.split(":", 1)[1].strip() or text)
    return text


def case_features(service: str, failing: Sequence[Tuple[Sequence[float], object, str]],
                  constants: Sequence[str] = (), timeout_text: str = "") -> List[List[str]]:
    """For each failing case (input, answer, why), what its answer is (see
    :func:`describe_failures`), most specific first."""
    out = []
    for value, answer, why in failing:
        if isinstance(answer, str):
            out.append([_no_answer_words(answer, timeout_text)])
            continue
        words = []
        shown = format_numbers(answer)
        if shown in constants:
            words.append("every answer is the same: %s, whatever the input" % shown)
        out.append(words + _case_features(service, value, answer, why))
    return out


def describe_failures(service: str, failing: Sequence[Tuple[Sequence[float], object, str]],
                      constants: Sequence[str] = (), timeout_text: str = "",
                      ranking: Optional[Dict[str, int]] = None,
                      features: Optional[List[List[str]]] = None) -> Tuple[str, List[str]]:
    """What the wrong answers of one category are, when no usual mistake explains them:
    (the category's words, one note per case).

    service: one of Q4_SERVICES; failing: (input as the node received it, answer, why it is
    wrong) per failing case, the answer numbers or the str saying why there is none ("no answer
    within 2 s", "service error: ..."); constants: answers (as :func:`format_numbers` writes
    them) the service gives to several different inputs; timeout_text: the service's first
    "no answer within T s" (for the cases not asked after it); ranking: {words: how many of the
    service's failing cases they fit}, which decides between words that fit as many cases of
    the category; features: :func:`case_features` of ``failing`` when known.

    The answers are compared with the right ones for what change of them they are: not finite
    (and where: at the identity, at half turns, at gimbal lock, ...), the right numbers in
    another order or with signs changed (the conjugate, (w, x, y, z) order, ...), scaled, one
    answer whatever the input, the right angle about a wrong axis, the right axis with a wrong
    angle; no answer (a hang, with its timeout; an error, with its text).  The words name the
    change most cases share, with how many cases it explains when not all; when no change fits
    more than half, an example: the input, the answer and the right one, in numbers.  Never "".
    """
    found = features if features is not None else case_features(service, failing, constants, timeout_text)
    notes = [f[0] if f else "" for f in found]
    own = [k for k, (_, _, why) in enumerate(failing) if not why.startswith(_PAIR_WHY)]
    if own and len(own) < len(failing):     # cases failing only for their partner's answer
        words, _ = describe_failures(service, [failing[k] for k in own], constants, timeout_text, ranking,
                                     [found[k] for k in own])
        return words + "; so q and -q get different answers", notes
    n = len(failing)
    counts: Dict[str, int] = {}
    for f in found:
        for w in dict.fromkeys(f):
            counts[w] = counts.get(w, 0) + 1
    hang = [w for w in counts if HANGS in w or w.startswith(SERVICE_ERROR_WORDS)]
    rest = ""
    if counts and 2 * max(counts.values()) > n:
        top = max(counts.values())
        rank = ranking or {}
        best = min((w for w in counts if counts[w] == top), key=lambda w: -rank.get(w, 0))
        text = best if top == n else "%s (%d of %d wrong cases)" % (best, top, n)
        rest = "; ".join(w for w in hang if w != best)
        return (text + ("; " + rest if rest else "")), notes
    numeric = [(v, a) for (v, a, _), f in zip(failing, found) if not isinstance(a, str) and not f]
    if not numeric:
        numeric = [(v, a) for v, a, _ in failing if not isinstance(a, str)]
    if not numeric:
        return "; ".join(hang) or notes[0], notes
    value, answer = numeric[0]
    text = ("answers that are no simple change of the right ones (order, signs, scale, the inverse, one "
            "answer for all): for %s %s the answer is %s, the right one %s"
            % ("the matrix" if service == "rotmat2quat" else "q =", format_numbers(value), format_numbers(answer),
               format_numbers(_expected_answer(service, value))))
    top = max((c for w, c in counts.items() if w not in hang), default=0)
    if top >= 2:            # a change that explains some of the cases: named first, with how many
        rank = ranking or {}
        best = min((w for w in counts if counts[w] == top and w not in hang), key=lambda w: -rank.get(w, 0))
        text = "%s (%d of %d wrong cases); the others are %s" % (best, top, n, text)
    if hang:
        text += "; " + "; ".join(hang)
    return text, notes


def _repeated_answers(failing: Sequence[Tuple[Sequence[float], object, str]]) -> List[str]:
    """The answers (as format_numbers writes them) given to at least three different inputs
    among a service's failing cases."""
    seen: Dict[str, set] = {}
    for value, answer, _ in failing:
        if isinstance(answer, str) or not np.isfinite(np.asarray(answer, dtype=float)).all():
            continue
        seen.setdefault(format_numbers(answer), set()).add(format_numbers(value))
    return [k for k, inputs in seen.items() if len(inputs) >= 3]


def diagnose_zyx(q, answer, error_text: str = "", tiny: bool = False, ordered: bool = True) -> str:
    """The most specific usual mistake a wrong quat2zyx answer equals, or "" (see causes_zyx)."""
    found = causes_zyx(q, answer, error_text, tiny, ordered)
    return found[0] if found else ""


def diagnose_rotvec(q, answer, error_text: str = "", tiny: bool = False, ordered: bool = True) -> str:
    """The most specific usual mistake a wrong quat2rodrigues answer equals, or "" (see
    causes_rotvec)."""
    found = causes_rotvec(q, answer, error_text, tiny, ordered)
    return found[0] if found else ""


def _judge_and_causes(service: str):
    if service == "quat2zyx":
        return judge_zyx, causes_zyx
    if service == "quat2rodrigues":
        return judge_rotvec, causes_rotvec
    if service == "rotmat2quat":
        return judge_quat, causes_quat
    raise ValueError("unknown service %r (expected one of %s)" % (service, ", ".join(Q4_SERVICES)))


def _cases(n):
    return "case" if n == 1 else "cases"


#: Share of a service's failing cases one cause must explain to name every category.
SERVICE_CAUSE_SHARE = 0.8


def _majority(explained: List[List[str]], shown: int = 3) -> str:
    """The cause explaining the most of ``explained`` (one list of causes per case), when it
    explains more than half of them; causes explaining the same number are joined with "; or "
    (at most ``shown``), in the order first met.  "" when no cause explains more than half."""
    n = len(explained)
    counts: Dict[str, int] = {}
    order: List[str] = []
    for found in explained:
        for c in found:
            if c not in counts:
                counts[c] = 0
                order.append(c)
            counts[c] += 1
    best = max(counts.values()) if counts else 0
    if 2 * best <= n:
        return ""
    return "; or ".join([c for c in order if counts[c] == best][:shown])


def grade_rotation_service(service: str, part: str, cases: Sequence[RotationCase], answers: Sequence,
                           request_layout: Optional[Layout] = None,
                           response_layout: Optional[Layout] = None) -> List[Check]:
    """One Check per category of ``cases`` (in ROTATION_CATEGORIES order).

    service: "quat2zyx", "quat2rodrigues" or "rotmat2quat".  answers[k]: the numbers returned
    for cases[k], or a str saying why there is none ("service error: ...", "timeout after 2 s").
    request_layout: where the request puts the input (None: float64, order a convention); each
    answer is judged against ``request_layout.delivered(case.value)``.  response_layout: where
    the answer came from (None: float64); gives the range slack and the precision tolerance.

    Status of a category: FAIL when any case fails (ADVICE for NON_UNIT), else ADVICE when any
    case is right but imprecise or has advice (a tiny rotation lost), else PASS.  The diagnosis
    (the "likely cause") is named only when one cause explains more than half of the
    category's failing cases (see :func:`causes_zyx`); for an ADVICE category, the advice most
    of its advised cases share.  A category with failing cases that no cause explains gets the
    words of :func:`describe_failures` instead: every failing category has a diagnosis.
    """
    judge, causes = _judge_and_causes(service)
    slack = response_layout.range_slack if response_layout is not None else RANGE_SLACK
    precision = response_layout.precision_tol if response_layout is not None else PRECISION_TOL
    if service == "rotmat2quat":
        ordered = response_layout.ordered if response_layout is not None else True
    else:
        ordered = request_layout.ordered if request_layout is not None else True
    width = 4 if service == "rotmat2quat" else 3
    values = [request_layout.delivered(c.value) if request_layout is not None else tuple(c.value)
              for c in cases]
    pair_tol = max(1e-6, 4.0 * slack)
    checks = []
    wrong: Dict[str, list] = {}          # category -> (input, answer, why) of its failing cases
    service_wide: List[Tuple[str, List[str]]] = []
    order = [c for c in ROTATION_CATEGORIES if any(k.category == c for k in cases)]
    labels = {k.label: i for i, k in enumerate(cases)}
    for cat in order:
        tiny = cat == TINY
        idx = [i for i, k in enumerate(cases) if k.category == cat]
        failures: List[Failure] = []
        explained: List[List[str]] = []
        imprecise = []
        advised: List[List[str]] = []
        failed_w = []
        raw = []
        worst = 0.0
        for i in idx:
            case, answer, value = cases[i], answers[i], values[i]
            given = format_numbers(value)
            if isinstance(answer, str):
                expected = judge(value, (0.0,) * width).expected
                found = causes(value, None, answer)
                note = found[0] if found else ""
                failures.append(Failure(case.label, given, answer, format_numbers(expected), "no answer", note))
                explained.append(found)
                raw.append((value, answer, "no answer"))
                if cat not in ADVICE_CATEGORIES:
                    service_wide.append((cat, found))
                failed_w.append(value[3] if width == 3 else 0.0)
                worst = math.inf
                continue
            v = judge(value, answer, tiny=tiny, slack=slack, precision=precision)
            worst = max(worst, v.error)
            if v.ok and case.pair and service != "rotmat2quat":
                other = answers[labels[case.pair]]
                if not isinstance(other, str) and _finite3(other):
                    diff = float(np.max(np.abs(np.subtract(answer, other))))
                    angle = abs(rotations.quat_to_zyx(value)[1]) if service == "quat2zyx" else 0.0
                    half = (service == "quat2rodrigues"
                            and abs(float(np.linalg.norm(answer)) - _PI) < 1e-9 + 2.0 * slack)
                    if diff > pair_tol and angle < _PI / 2 - 1e-6 and not half:
                        v = Verdict(False, diff, v.expected, "%s (by %.3g)" % (_PAIR_WHY, diff))
            if not v.ok:
                found = causes(value, answer, tiny=tiny, ordered=ordered, slack=slack)
                failures.append(Failure(case.label, given, format_numbers(answer), format_numbers(v.expected),
                                        v.why, found[0] if found else ""))
                explained.append(found)
                raw.append((value, answer, v.why))
                failed_w.append(value[3] if width == 3 else 0.0)
                if cat not in ADVICE_CATEGORIES:
                    service_wide.append((cat, found if ordered else
                                         causes(value, answer, tiny=tiny, ordered=True, slack=slack)))
            elif not v.precise or v.advice:
                imprecise.append((case.label, v.error))
                advised.append([v.advice] if v.advice else [])
        n = len(idx)
        diagnosis = _majority(explained) if failures else ""
        if diagnosis:
            # each case's note: the category's cause when it explains that case too
            named = diagnosis.split("; or ")
            for f, found in zip(failures, explained):
                shared = [c for c in named if c in found]
                if shared:
                    f.note = shared[0]
        if failures:
            status = ADVICE if cat in ADVICE_CATEGORIES else FAIL
            summary = "%d of %d %s wrong" % (len(failures), n, _cases(n))
            if cat in ADVICE_CATEGORIES:
                summary += " (advice only: the coursework does not ask for non-unit input)"
                if cat == NON_UNIT and width == 3 and all(w < 0 for w in failed_w) \
                        and any(cases[i].value[3] > 0 for i in idx):
                    summary += "; only inputs with w < 0 fail (see the w < 0 category)"
        elif imprecise:
            status = ADVICE
            label, err = max(imprecise, key=lambda t: t[1])
            if tiny:
                summary = ("%d %s right as matrices, %d lost or imprecise as tiny rotations "
                           "(worst relative error %.3g at %s)" % (n, _cases(n), len(imprecise), err, label))
            else:
                summary = ("%d %s right, %d less precise than %.0e (worst %.3g at %s)"
                           % (n, _cases(n), len(imprecise), precision, err, label))
            diagnosis = _majority(advised)
            if cat in (GIMBAL, NEAR_GIMBAL):
                diagnosis = "precision lost next to gimbal lock (asin is ill-conditioned near +-1; use atan2)"
        else:
            status = PASS
            summary = "%d %s right (worst error %.2g)" % (n, _cases(n), worst)
        checks.append(Check(part, cat, status, summary, failures, diagnosis, cases=n))
        wrong[cat] = raw
    _service_cause(checks, service_wide, ordered)
    _describe_rest(service, checks, wrong, cases, values)
    return checks


def _describe_rest(service: str, checks: List[Check], wrong: Dict[str, list], cases, values):
    """Every check with failing cases and no named cause gets :func:`describe_failures`' words
    (and its cases' notes), with "only inputs with w < 0 fail" when that is so across the
    service (quaternion inputs)."""
    every = [f for cat in wrong for f in wrong[cat]]
    constants = _repeated_answers(every)
    only_w_negative = ""
    if service != "rotmat2quat" and every:
        failing_w = [float(v[3]) for v, _, why in every if not why.startswith(_PAIR_WHY)]
        if all(w < 0 for w in failing_w) and any(float(v[3]) > 0 for v in values):
            only_w_negative = "; only inputs with w < 0 fail"
    timeouts = [a for _, a, _ in every if isinstance(a, str) and _NO_ANSWER.search(a)]
    timeout_text = timeouts[0] if timeouts else ""
    features = {cat: case_features(service, raw, constants, timeout_text) for cat, raw in wrong.items()}
    ranking: Dict[str, int] = {}
    for cat in features:
        for f in features[cat]:
            for w in dict.fromkeys(f):
                ranking[w] = ranking.get(w, 0) + 1
    for check in checks:
        raw = wrong.get(check.name) or []
        if check.diagnosis or not check.failures or not raw:
            continue
        words, notes = describe_failures(service, raw, constants, timeout_text, ranking, features[check.name])
        check.diagnosis = words + only_w_negative
        for f, note in zip(check.failures, notes):
            if not f.note:
                f.note = note


def _service_cause(checks: List[Check], failing: List[Tuple[str, List[str]]], ordered: bool):
    """One cause for the whole service when it explains nearly all of its failing cases
    (:data:`SERVICE_CAUSE_SHARE` of them, at least three): it then names every failing category
    in which it explains more than half, instead of a coincidence of that category's few cases.
    A w-first cause for a request whose fields are named (``ordered`` False) must explain every
    failing case."""
    n = len(failing)
    if n < 3:
        return
    counts: Dict[str, int] = {}
    for _, found in failing:
        for c in set(found):
            counts[c] = counts.get(c, 0) + 1
    if not counts:
        return
    best = max(counts, key=lambda c: (counts[c], -len(c)))
    need = n if ("w-first" in best and not ordered) else SERVICE_CAUSE_SHARE * n
    if counts[best] < need:
        return
    for check in checks:
        if check.status != FAIL:
            continue
        mine = [found for cat, found in failing if cat == check.name]
        if mine and 2 * sum(best in found for found in mine) > len(mine):
            check.diagnosis = best


# --------------------------------------------------------------------------------------------
# which service is which
# --------------------------------------------------------------------------------------------
_ZYX_WORDS = ("zyx", "euler", "rpy")
_ROD_WORDS = ("rod", "rotvec", "rotation_vector", "axis")
_MAT_WORDS = ("rotmat", "matrix", "mat2", "matto", "2quat", "toquat")


def _maybe(fields, role) -> Optional[Layout]:
    try:
        return map_layout(fields, role)
    except LayoutError:
        return None


def classify_service(name: str, srv_type: str, request_fields, response_fields
                     ) -> Optional[Tuple[str, Layout, Layout]]:
    """Which Q4 service an advertised service is, from what its request and response map onto.

    name: the service name ("/quat2zyx"); srv_type: its type ("cw1q4_srv/quat2zyx");
    request_fields, response_fields: ``(name, type)`` pairs as for :func:`map_layout`.
    Returns (kind, request_layout, response_layout), kind one of Q4_SERVICES, or None.

    * request a quaternion and response three numbers: "quat2zyx" or "quat2rodrigues", told
      apart by the words of the name and the type (zyx, euler, rpy -> zyx; rod, rotvec,
      rotation_vector, axis -> rodrigues; so /quatozyx and /quattorodrigues too) or a response of
      roll, pitch, yaw (-> zyx);
    * request nine matrix numbers (any matrix layout, rows included) and response a quaternion:
      "rotmat2quat";
    * when the fields fit more than one (a float64[] request and response), the words of the
      name and the type decide (rotmat, matrix, toquat, 2quat -> rotmat2quat).

    None when the fields map onto nothing, or the words do not tell the candidates apart (both
    zyx and rodrigues words, or none): never a guess.
    """
    text = ("%s %s" % (name, srv_type)).lower()
    req_q = _maybe(request_fields, "quaternion")
    req_m = _maybe(request_fields, "matrix")
    res_zyx = _maybe(response_fields, "zyx")
    res_vec = _maybe(response_fields, "vector")
    res_q = _maybe(response_fields, "quaternion")
    zyx_words = any(w in text for w in _ZYX_WORDS)
    rod_words = any(w in text for w in _ROD_WORDS)
    mat_words = any(w in text for w in _MAT_WORDS)
    candidates = []          # (kind, request layout, response layout, named by words)
    if req_q is not None and (res_zyx is not None or res_vec is not None):
        named_rpy = res_zyx is not None and res_vec is None      # roll, pitch, yaw
        zyx = zyx_words or named_rpy
        if zyx and not rod_words:
            candidates.append(("quat2zyx", req_q, res_zyx if res_zyx is not None else res_vec, True))
        elif rod_words and not zyx and res_vec is not None:
            candidates.append(("quat2rodrigues", req_q, res_vec, True))
        elif not (zyx or rod_words):
            candidates.append(("quat2zyx or quat2rodrigues", req_q, res_vec, False))
        else:
            return None
    if req_m is not None and res_q is not None:
        candidates.append(("rotmat2quat", req_m, res_q, mat_words))
    named = [c for c in candidates if c[3]]
    if len(candidates) == 1 and candidates[0][3]:
        kind, lin, lout, _ = candidates[0]
    elif len(candidates) == 1 and candidates[0][0] == "rotmat2quat":
        kind, lin, lout, _ = candidates[0]          # the fields alone say it: 9 numbers -> quaternion
    elif len(named) == 1:
        kind, lin, lout, _ = named[0]
    else:
        return None
    if kind not in Q4_SERVICES:
        return None
    return kind, lin, lout

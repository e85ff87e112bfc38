"""Q4, the rotation services: the cases asked, what a right answer is, the usual mistakes.

Quaternions ``(x, y, z, w)``, radians (see :mod:`cw1.rotations`):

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

:func:`diagnose_zyx` and :func:`diagnose_rotvec` name the usual mistakes when an answer matches
one (degrees for radians, a quaternion read w-first, theta = 2 acos(w) for w < 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Sequence, Tuple

import numpy as np

from cw1 import rotations
from .results import ADVICE, FAIL, PASS, Check, Failure, format_numbers

__all__ = [
    "ROT_TOL", "PRECISION_TOL", "RANGE_SLACK", "TINY_REL_TOL", "UNIT_TOL",
    "IDENTITY", "RANDOM", "SIGN", "GIMBAL", "NEAR_GIMBAL", "TINY", "HALF_TURN", "NEGATIVE_W",
    "NON_UNIT", "ROTATION_CATEGORIES", "ADVICE_CATEGORIES",
    "RotationCase", "quaternion_cases", "matrix_cases", "Verdict",
    "judge_zyx", "judge_rotvec", "judge_quat", "diagnose_zyx", "diagnose_rotvec",
    "grade_rotation_service",
]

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


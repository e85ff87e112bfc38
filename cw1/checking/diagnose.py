"""Naming the mistakes of a node's DH table: the identified table against the reference family.

The table a node implements (:func:`cw1.checking.identify.identify_table`) is compared, parameter
by parameter, with the nearest member of the family of tables that level (a) accepts (pure
Python + numpy, no ROS).  Metres, radians; rows 1..5.

* **5b** (:func:`family_5b`), the coursework figure's table (:data:`cw1.models.YOUBOT_5B`) and
  its variants: alpha1 = -+90 deg with theta2 = alpha1 (the twist sign with its theta offset),
  alpha2 and alpha3 each 0 or 180 deg, alpha4 and theta4 each -+90 deg with d5 = 0.218 *
  sign(alpha4) * sign(theta4), alpha5 0 or 180 deg; theta1 and theta5 free (a theta1 offset
  turns the whole arm, level (b); x5 is nobody's business); every joint turning with +q.
* **5d** (:func:`family_5d`), the table :func:`cw1.urdf_dh.derive` gives for the course URDF
  (``ReferenceArm.model``) and every table whose frames differ from it only in what level (a)
  leaves free: each frame's x axis reversed (Rz(pi) on frame i: theta_i + pi, a_i and alpha_i
  negated, theta_{i+1} + pi) or its z axis reversed (Rx(pi) on frame i: alpha_i + pi; the next
  row turns the other way: sign, theta and d of row i+1 negated, alpha_{i+1} + pi), frames 2 and
  3 slid along their z axes (joints 2, 3, 4 are parallel: d_i + delta, d_{i+1} - delta; a slide
  only when it leaves fewer differing d's, so a wrong d alone is named as the student wrote it),
  frame 5 anywhere on joint 5's axis with any x axis (d5 and theta5 free).  The nearest member
  is found by dynamic programming over the frames' flips (row i depends on frames i-1 and i).

A table read as **modified** (Craig) DH (:attr:`cw1.checking.identify.Table.convention`) is also
compared with the modified tables of the same arm (:func:`modified_of`: row i holds a(i-1),
alpha(i-1) of the standard row i-1 -- a0 = alpha0 = 0 in row 1 -- and d_i, theta_i, the joint's
sign of the standard row i; the link Rx(alpha(i-1)) Tx(a(i-1)) Rz(theta_i) Tz(d_i)), with the same
freedoms carried over (each standard frame's flips and slides are the modified frames', and
frame 1's z may point down joint 1's axis: alpha0 = pi, row 1 turning the other way, theta1 and
d1 negated, alpha1 + pi), and the nearer of the two is the reference: a correct modified table
gets the convention as its only cause and its own rows as the reference's, the figure's
standard numbers put in the modified link get the convention alone too (compared with the
standard table), and a wrong parameter is named in the row the student wrote it in ("a2" for
row 3's a(i-1) of a modified table).

The nearest member is the one with the fewest differing parameters (then the smallest sum of
differences, then the reference itself), a joint's sign counted as a parameter; the row's free
parameters take the student's values.  A parameter differs when lengths are more than
POS_TOL (5e-4 m) apart, angles more than ANG_TOL (2e-3 rad) after wrapping.  What differs is
said in the student's terms with both values (:class:`Difference`), and the differences are
summed up in sentences a marker can paste (:attr:`Diagnosis.causes`): each kind of mistake once,
with the rows it touches.  Only a table that failed level (a) gets differences and causes
(``failed=False`` gives the nearest member and nothing else): a cause is never offered for what
the level accepts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from itertools import product
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from cw1.models import JOINT_NAMES, YOUBOT_5B
from .identify import Row, Table, _wrap
from .tolerances import ANG_TOL, POS_TOL

__all__ = ["MODIFIED_WORDS", "NO_FUNCTION_WORDS", "RefRow", "Difference", "Diagnosis", "family_5b", "family_5d",
           "modified_of", "diagnose_table", "table_json"]

_PI = math.pi
_PARAMS = ("a", "alpha", "d", "theta")
#: The cause of frames none of which follows the readings.
NO_FUNCTION_WORDS = ("no frame follows the readings sent: F(i-1)^-1·Fi is no function of any joint reading "
                     "(frames of other readings, frames that move on their own, or readings not used)")
#: The cause of a table of modified (Craig) DH frames.
MODIFIED_WORDS = ("modified (Craig) DH frames; the question asks for standard DH "
                  "(A_i = Rz(θi)·Tz(di)·Tx(ai)·Rx(αi))")


@dataclass(frozen=True)
class RefRow:
    """One row of a reference table, driven by arm_joint_``row`` with ``sign``; theta the
    constant offset; free: the parameters any value of which is right ("theta", "d"); form:
    "standard" (the link Rz(theta) Tz(d) Tx(a) Rx(alpha)) or "modified" (Rx(alpha) Tx(a) Rz(theta)
    Tz(d), a and alpha those of the standard row before)."""

    row: int
    sign: int
    a: float
    alpha: float
    d: float
    theta: float
    free: Tuple[str, ...] = ()
    form: str = "standard"

    def with_(self, **kw) -> "RefRow":
        values = dict(row=self.row, sign=self.sign, a=self.a, alpha=self.alpha, d=self.d, theta=self.theta,
                      free=self.free, form=self.form)
        values.update(kw)
        values["alpha"] = _wrap(values["alpha"])
        values["theta"] = _wrap(values["theta"])
        return RefRow(**values)

    def to_json(self) -> Dict:
        return {"row": int(self.row), "joint": JOINT_NAMES[self.row - 1], "sign": int(self.sign), "form": self.form,
                "a": float(self.a), "alpha": float(self.alpha), "d": float(self.d), "theta": float(self.theta),
                "residual": {"position": 0.0, "angle": 0.0}, "scale": 1.0}


@dataclass(frozen=True)
class Difference:
    """One cell of the student's table that differs from the nearest reference: row 1..5, param
    ("joint", "sign", "scale", "form", "a", "alpha", "d", "theta"), both values (as in the table's
    JSON: a joint name or None, an int sign, a float, a form's words) and the words."""

    row: int
    param: str
    student: object
    reference: object
    words: str

    def to_json(self) -> Dict:
        def plain(v):
            if isinstance(v, (float, np.floating)):
                v = float(v)
                return v if math.isfinite(v) else None
            if isinstance(v, (np.integer,)):
                return int(v)
            return v
        return {"row": int(self.row), "param": self.param, "student": plain(self.student),
                "reference": plain(self.reference), "words": self.words}


@dataclass
class Diagnosis:
    """The nearest reference table (:class:`RefRow` rows), the differences of the student's table
    from it, and the causes (sentences, each kind of mistake once)."""

    kind: str
    reference: List[RefRow]
    differences: List[Difference] = field(default_factory=list)
    causes: List[str] = field(default_factory=list)


# --------------------------------------------------------------------------------------------
# the families
# --------------------------------------------------------------------------------------------
def _rows_of(model) -> List[RefRow]:
    return [RefRow(i + 1, int(model.polarity[i]), float(model.a[i]), _wrap(model.alpha[i]), float(model.d[i]),
                   _wrap(model.offset[i] + model.theta[i])) for i in range(5)]


def family_5b() -> List[List[RefRow]]:
    """The 5b tables level (a) accepts (see the module doc), YOUBOT_5B's first; theta1 and
    theta5 free (their value here: YOUBOT_5B's)."""
    return [list(m) for m in _family_5b()]


@lru_cache(maxsize=1)
def _family_5b() -> Tuple[Tuple[RefRow, ...], ...]:
    base = _rows_of(YOUBOT_5B)
    out = []
    h = _PI / 2
    for al1, al2, al3, al4, th4, al5 in product((-h, h), (0.0, _PI), (0.0, _PI), (-h, h), (-h, h), (0.0, _PI)):
        d5 = YOUBOT_5B.d[4] * (1.0 if (al4 > 0) == (th4 > 0) else -1.0)
        out.append((base[0].with_(alpha=al1, free=("theta",)), base[1].with_(alpha=al2, theta=al1),
                    base[2].with_(alpha=al3), base[3].with_(alpha=al4, theta=th4),
                    base[4].with_(alpha=al5, d=d5, free=("theta",))))
    return tuple(out)


def _next_x(r: RefRow) -> RefRow:
    return r.with_(theta=r.theta + _PI)


def _next_z(r: RefRow) -> RefRow:
    return r.with_(sign=-r.sign, theta=-r.theta, d=-r.d, alpha=r.alpha + _PI)


def _own_x(r: RefRow) -> RefRow:
    return r.with_(theta=r.theta + _PI, a=-r.a, alpha=-r.alpha)


def _own_z(r: RefRow) -> RefRow:
    return r.with_(alpha=r.alpha + _PI)


def _flipped(r: RefRow, before: int, own: int) -> RefRow:
    """Row r of a table whose frame before it (before) and its own frame (own) are flipped:
    bit 1 the x axis reversed (Rz(pi) on the frame), bit 2 the z axis reversed (Rx(pi)), the x
    flip first.  x reversed on frame i: theta_i + pi, a_i, alpha_i negated, theta_{i+1} + pi; z
    reversed: alpha_i + pi, and row i+1 turns the other way (sign, theta, d negated, alpha + pi)."""
    if before & 1:
        r = _next_x(r)
    if before & 2:
        r = _next_z(r)
    if own & 1:
        r = _own_x(r)
    if own & 2:
        r = _own_z(r)
    return r


#: The flips each frame 1..5 of a 5d table may have (frame 5: z only; its x is free).
_FLIPS_5D = ((0, 1, 2, 3),) * 4 + ((0, 2),)


def _base_5d(model) -> List[RefRow]:
    base = _rows_of(model)
    base[4] = base[4].with_(free=("theta", "d"))
    return base


def family_5d(model) -> List[List[RefRow]]:
    """The 5d tables level (a) accepts that differ from ``model``'s (the derived URDF table) by
    reversed x and z axes of frames 1..4 and frame 5's z (see the module doc): 512 tables, the
    model's first; d5 and theta5 free, the slides of frames 2 and 3 applied when matching
    (:func:`diagnose_table` finds the nearest one without listing them)."""
    base = _base_5d(model)
    out = []
    for flips in product(*_FLIPS_5D):
        out.append([_flipped(base[i], flips[i - 1] if i else 0, flips[i]) for i in range(5)])
    return out


#: Frame 0 (base_link) as a row: the a0, alpha0 of a modified table's row 1.
_ROW0 = RefRow(0, 1, 0.0, 0.0, 0.0, 0.0)
#: The flips of frames 0..5 in a modified table of the 5d arm: frame 0's z (frame 1's z down
#: joint 1's axis), then as :data:`_FLIPS_5D`.
_FLIPS_5D_MODIFIED = ((0, 2),) + _FLIPS_5D


def _modified_row(before: RefRow, own: RefRow) -> RefRow:
    """Modified row ``own.row``: a, alpha of the standard row before it (``_ROW0`` for row 1),
    d, theta, sign and free parameters of its own standard row."""
    return own.with_(a=before.a, alpha=before.alpha, form="modified")


def modified_of(member: Sequence[RefRow], frame0: int = 0) -> List[RefRow]:
    """The modified (Craig) DH table of the arm a standard table ``member`` describes: row i
    holds a(i-1), alpha(i-1) (row 1: a0 = alpha0 = 0) and d_i, theta_i, sign_i (the same frames
    but frame i on joint i's axis, frame 5 on joint 5's: the standard row 5's a5, alpha5 are
    left out).  frame0: 2 for frame 1's z pointing down joint 1's axis (alpha0 = pi; row 1 turns
    the other way, theta1 and d1 negated, alpha1 + pi), 0 otherwise."""
    rows = list(member)
    rows[0] = _flipped(rows[0], frame0, 0)
    before = [_flipped(_ROW0, 0, frame0)] + rows[:-1]
    return [_modified_row(b, r) for b, r in zip(before, rows)]


@lru_cache(maxsize=1)
def _family_5b_modified() -> Tuple[Tuple[RefRow, ...], ...]:
    """The modified tables of the 5b family (:func:`modified_of` of each, frame 1's z either way)."""
    return tuple(tuple(modified_of(m, f0)) for m in _family_5b() for f0 in (0, 2))


# --------------------------------------------------------------------------------------------
# matching
# --------------------------------------------------------------------------------------------
def _differs(param, s, r) -> float:
    """0 when equal within tolerance, else the difference over its tolerance."""
    if param in ("a", "d"):
        e = abs(s - r) / POS_TOL
    else:
        e = abs(_wrap(s - r)) / ANG_TOL
    return 0.0 if e <= 1.0 else e


def _dh_row(row: Row) -> bool:
    return row.dh and all(getattr(row, p) is not None for p in _PARAMS)


def _cost(student: Sequence[Row], member: Sequence[RefRow]) -> Tuple[int, float]:
    count, total = 0, 0.0
    for s, r in zip(student, member):
        if s.joints == (r.row - 1,) and s.sign != r.sign:
            count += 1
        if not _dh_row(s):
            continue
        for p in _PARAMS:
            if p in r.free:
                continue
            e = _differs(p, getattr(s, p), getattr(r, p))
            if e:
                count += 1
                total += min(e, 1e6)
    return count, total


def _settle_free(student, member) -> List[RefRow]:
    """The member with its free parameters set to the student's values (where defined)."""
    out = []
    for s, r in zip(student, member):
        kw = {p: getattr(s, p) for p in r.free if _dh_row(s)}
        out.append(r.with_(**kw) if kw else r)
    return out


def _slides(student, member) -> List[RefRow]:
    """Frames 2 and 3 of a 5d member slid along their z axes (parallel joint axes) so that the
    fewest d's differ (no slide when that is as good).  Sliding frame i by delta: d_i +
    delta * cos(alpha_i), d_(i+1) - delta; alpha_i is row i+1's in a modified member."""
    rows = list(member)
    for i in (1, 2):                                   # frames 2 and 3 (0-based rows 1, 2)
        r, nxt = rows[i], rows[i + 1]
        alpha = nxt.alpha if r.form == "modified" else r.alpha
        if abs(math.sin(alpha)) > 1e-9:
            continue
        c = math.cos(alpha)
        deltas = [0.0]
        s, sn = student[i], student[i + 1]
        if _dh_row(s):
            deltas.append((s.d - r.d) / c)
        if _dh_row(sn):
            deltas.append(nxt.d - sn.d)
        best = None
        for delta in deltas:
            trial = (r.with_(d=r.d + delta * c), nxt.with_(d=nxt.d - delta))
            count, total = _cost(student[i:i + 2], trial)
            cost = (count, delta != 0.0, total)      # a slide only when it leaves fewer differences
            if best is None or cost < best[0]:
                best = (cost, trial)
        rows[i], rows[i + 1] = best[1]
    return rows


def _nearest(student: Sequence[Row], family) -> List[RefRow]:
    """The member of ``family`` nearest to the student's rows (free parameters, which the cost
    leaves out, set to the student's values)."""
    best = None
    for member in family:
        cost = _cost(student, member)
        if best is None or cost < best[0]:
            best = (cost, member)
    return _settle_free(student, best[1])


def _nearest_5d(student: Sequence[Row], model) -> List[RefRow]:
    """The nearest member of :func:`family_5d` by dynamic programming over the frames' flips
    (row i depends on the flips of frames i-1 and i only); d2, d3, d4 are matched afterwards by
    the slides of frames 2 and 3."""
    base = _base_5d(model)
    layers = []                                         # per frame: {flip: (cost, member rows)}
    prev = {0: ((0, 0.0), [])}
    for i in range(5):
        layer = {}
        for own in _FLIPS_5D[i]:
            best = None
            for before, (cost, rows) in prev.items():
                r = _flipped(base[i], before, own)
                c = _cost(student[i:i + 1], [r.with_(free=r.free + ("d",))] if i in (1, 2, 3) else [r])
                total = (cost[0] + c[0], cost[1] + c[1])
                if best is None or total < best[0]:
                    best = (total, rows + [r])
            layer[own] = best
        layers.append(layer)
        prev = layer
    rows = min(prev.values(), key=lambda v: v[0])[1]
    return _slides(student, _settle_free(student, rows))


def _nearest_5d_modified(student: Sequence[Row], model) -> List[RefRow]:
    """The nearest modified table of the 5d arm (:func:`modified_of` of a :func:`family_5d`
    member, frame 1's z either way) by dynamic programming over the frames' flips: modified row
    i depends on the flips of frames i-2, i-1 (its a, alpha) and i (its d, theta, sign), so the
    state is the flips of the last two frames; d2, d3, d4 matched afterwards by the slides."""
    base = _base_5d(model)
    flips = _FLIPS_5D_MODIFIED
    # state (flip of frame i-1, flip of frame i) -> (cost, modified rows, standard row i)
    prev = {}
    for f0 in flips[0]:
        row0 = _flipped(_ROW0, 0, f0)
        for f1 in flips[1]:
            std = _flipped(base[0], f0, f1)
            r = _modified_row(row0, std)
            prev[(f0, f1)] = (_cost(student[:1], [r]), [r], std)
    for i in range(1, 5):                               # 0-based rows 1..4
        layer = {}
        for (before, mid), (cost, rows, std_before) in prev.items():
            for own in flips[i + 1]:
                std = _flipped(base[i], mid, own)
                r = _modified_row(std_before, std)
                c = _cost(student[i:i + 1], [r.with_(free=r.free + ("d",))] if i in (1, 2, 3) else [r])
                total = (cost[0] + c[0], cost[1] + c[1])
                if (mid, own) not in layer or total < layer[(mid, own)][0]:
                    layer[(mid, own)] = (total, rows + [r], std)
        prev = layer
    rows = min(prev.values(), key=lambda v: v[0])[1]
    return _slides(student, _settle_free(student, rows))


# --------------------------------------------------------------------------------------------
# words
# --------------------------------------------------------------------------------------------
def _m(v) -> str:
    return "%.4g m" % (0.0 if abs(v) < 5e-13 else v)


def _rad(v) -> str:
    v = 0.0 if abs(v) < 5e-13 else v
    return "%.4g rad (%.4g deg)" % (v, math.degrees(v))


_GREEK = {"a": "a", "alpha": "α", "d": "d", "theta": "θ"}


def _length_words(kind, param, i, s, r) -> str:
    name = "%s%d" % (param, i)
    if i == 0:                                          # a0 of a modified table
        return "%s = %s; the %s arm has %s (joint 1 turns about base_link's z axis)" % (
            name, _m(s), "figure's" if kind == "5b" else "URDF", _m(r))
    if kind == "5b":
        return "%s = %s; the figure's is %s" % (name, _m(s), _m(r))
    if param == "a" and i < 5:
        return "%s = %s; in the URDF joint %d's axis is %s off joint %d's line" % (name, _m(s), i + 1, _m(abs(r)), i)
    if param == "d" and i == 1:
        return "%s = %s; in the URDF the axis of arm_joint_2 is %s above base_link" % (name, _m(s), _m(r))
    return "%s = %s; the URDF's is %s" % (name, _m(s), _m(r))


def _angle_words(kind, param, i, s, r, sign=1) -> str:
    """'θ3 offset = 0.3 rad (17.19 deg); the figure's is 0 rad (0 deg) (θ3 = offset + q3)', the
    reference's sign in the parenthesis; 'α1 = …; the figure's is …'."""
    whose = "the figure's" if kind == "5b" else "the URDF's"
    if param == "alpha" and i == 0:                     # alpha0 of a modified table
        return "α0 = %s; the %s arm has %s (joint 1 turns about base_link's z axis)" % (
            _rad(s), "figure's" if kind == "5b" else "URDF", _rad(r))
    if param == "theta":
        return "θ%d offset = %s; %s is %s (θ%d = offset %s q%d)" % (
            i, _rad(s), whose, _rad(r), i, "-" if sign < 0 else "+", i)
    return "α%d = %s; %s is %s" % (i, _rad(s), whose, _rad(r))


def _joint_phrase(row: Row, short: bool = False) -> str:
    """'frame 4 turns with arm_joint_5' (short: 'frame 4 with arm_joint_5')."""
    head = "frame %d %s" % (row.row, "with" if short else "turns with")
    if not row.joints:
        return head + " no arm joint"
    if len(row.joints) > 1 and len(set(row.joints)) == 1:
        k = row.joints[0]
        return "%s %s twice (the reading fed twice: θ%d = offset %s 2·q%d)" % (
            head, JOINT_NAMES[k], row.row, "-" if row.sign < 0 else "+", k + 1)
    if len(row.joints) > 1:
        return "%s %s together" % (head, " and ".join(JOINT_NAMES[k] for k in row.joints))
    return "%s %s" % (head, JOINT_NAMES[row.joints[0]])


def _list(nums) -> str:
    """'1, 2, 3' (the frames' numbers, as the old detector wrote them)."""
    return ", ".join(str(n) for n in nums)


def _compare(kind, table: Table, member: Sequence[RefRow]) -> List[Difference]:
    out = []
    rows = table.rows
    for idx, (s, r) in enumerate(zip(rows, member)):
        i = s.row
        prev = rows[idx - 1] if idx else None
        if s.form == "no frames":
            continue
        if s.form in ("no rotation", "not rigid"):
            words = ("frame %d published without rotation (an identity quaternion)" % i if s.form == "no rotation"
                     else "frame %d's rotation is not a rotation (not orthonormal)" % i)
            out.append(Difference(i, "form", s.form, "standard", words))
            continue
        if s.form == "not DH":
            if prev is not None and prev.form in ("no rotation", "not rigid"):
                continue                                # explained by the frame before
            if s.joints:
                words = "F%d^-1·F%d is not a DH link: %s, but not as Rz(θ)·Tz(d)·Tx(a)·Rx(α)" % (
                    i - 1, i, _joint_phrase(s))
            else:
                words = "F%d^-1·F%d is not a DH link of any reading" % (i - 1, i)
            out.append(Difference(i, "form", s.form, "standard", words))
            if len(s.joints) > 1:
                out.append(Difference(i, "joint", s.joint, JOINT_NAMES[i - 1], _joint_phrase(s)))
            continue
        if s.joints != (i - 1,):
            out.append(Difference(i, "joint", s.joint, JOINT_NAMES[i - 1], _joint_phrase(s)))
        elif s.sign != r.sign:
            out.append(Difference(i, "sign", s.sign, r.sign, "arm_joint_%d turns the other way: θ%d %s q%d"
                                  % (i, i, "-" if s.sign < 0 else "+", i)))
        if s.joints and s.scale != 1.0:
            out.append(Difference(i, "scale", s.scale, 1.0, "the reading of %s treated as degrees"
                                  % JOINT_NAMES[s.joints[0]]))
        if table.unit != 1.0:
            out.append(Difference(i, "form", "millimetres", "standard", "frame %d's lengths in millimetres" % i))
        if s.convention == "modified" and not s.both_forms:
            out.append(Difference(i, "form", "modified", "standard",
                                  "row %d is a modified (Craig) DH link Rx(α)·Tx(a)·Rz(θ)·Tz(d)" % i))
        if not _dh_row(s):
            continue
        for p in _PARAMS:
            if p in r.free:
                continue
            sv, rv = getattr(s, p), getattr(r, p)
            if not _differs(p, sv, rv):
                continue
            k = i - 1 if r.form == "modified" and p in ("a", "alpha") else i     # a(i-1), alpha(i-1)
            if p in ("a", "d"):
                words = _length_words(kind, p, k, sv, rv)
            else:
                words = _angle_words(kind, p, k, sv, rv, r.sign)
            out.append(Difference(i, p, sv, rv, words))
    return out


def _causes(kind, table: Table, diffs: List[Difference], member) -> List[str]:
    """Each kind of mistake once, in the order: frames without rotation, not rigid, millimetres,
    degrees, modified DH, joints, signs, not DH, the parameters."""
    out = []
    by = {}
    for d in diffs:
        by.setdefault((d.param, d.student if d.param == "form" else None), []).append(d)
    if ("form", "no rotation") in by:
        rows = [d.row for d in by[("form", "no rotation")]]
        out.append("frames published without rotation (identity quaternions): frame%s %s"
                   % ("s" if len(rows) > 1 else "", ", ".join(map(str, rows))))
    if ("form", "not rigid") in by:
        rows = [d.row for d in by[("form", "not rigid")]]
        out.append("frame%s %s: the rotation is not orthonormal (a quaternion not normalised, or a matrix "
                   "that is not a rotation)" % ("s" if len(rows) > 1 else "", _list(rows)))
    if ("form", "millimetres") in by:
        out.append("lengths in millimetres: the frames' origins are 1000 times the arm's (tf lengths are metres)")
    if ("scale", None) in by:
        rows = [d.row for d in by[("scale", None)]]
        out.append("joint readings treated as degrees (converted with radians())" +
                   ("" if len(rows) == 5 else ": frame%s %s" % ("s" if len(rows) > 1 else "", _list(rows))))
    if ("form", "modified") in by:
        out.append(MODIFIED_WORDS)
    joint_rows = sorted({d.row for d in diffs if d.param == "joint"})
    if joint_rows:
        rows = {r.row: r for r in table.rows}
        phrases = [_joint_phrase(rows[j], short=k > 0) for k, j in enumerate(joint_rows)]
        shifted = any(rows[j].joints and max(rows[j].joints) > j - 1 for j in joint_rows)
        text = ", ".join(phrases)                       # one sentence: a report splits causes at "; "
        if shifted:
            text += ": the readings are indexed by the table's row (a table with more rows than the arm has joints)"
        out.append(text)
    signs = [d.row for d in diffs if d.param == "sign"]
    if signs:
        if len(signs) == 5:
            out.append("every joint turns the other way: θi − qi where the table has θi + qi")
        else:
            words = " and ".join("arm_joint_%d" % j for j in signs)
            note = ""
            if kind == "5d" and set(signs) <= {1, 5}:
                note = " (in the URDF joints 1 and 5 turn about -z)"
            out.append("polarity: the frames follow %s turned the other way%s" % (words, note))
    not_dh = by.get(("form", "not DH"), [])
    framed = [r for r in table.rows if r.form != "no frames"]
    driven = {r.row for r in table.rows if r.joints}
    if len(not_dh) >= 2 and len(not_dh) == len(framed) and not driven & {d.row for d in not_dh}:
        out.append(NO_FUNCTION_WORDS)
    else:
        out.extend(d.words for d in not_dh)
    for d in diffs:
        if d.param in _PARAMS:
            out.append(d.words)
    return out


def diagnose_table(kind: str, table: Table, model=None, failed: bool = True) -> Diagnosis:
    """The diagnosis of an identified table (see the module doc).

    kind: "5b" or "5d"; model: the 5d reference table (a :class:`cw1.dh.DHModel`, the
    ``ReferenceArm.model``), needed for 5d; failed: level (a) failed (else only the nearest
    member is given).  ValueError for another kind or a 5d without model.
    """
    if kind not in ("5b", "5d"):
        raise ValueError("kind: expected '5b' or '5d', got %r" % (kind,))
    if kind == "5d" and model is None:
        raise ValueError("diagnose_table: kind '5d' needs the reference model")
    member = _nearest(table.rows, _family_5b()) if kind == "5b" else _nearest_5d(table.rows, model)
    if table.convention == "modified":
        # a modified table: the arm's modified table when it is as near (a correct modified
        # table is read as itself, not cell by cell against the standard rows)
        mod = (_nearest(table.rows, _family_5b_modified()) if kind == "5b"
               else _nearest_5d_modified(table.rows, model))
        if _cost(table.rows, mod) <= _cost(table.rows, member):
            member = mod
    if not failed:
        return Diagnosis(kind, member)
    diffs = _compare(kind, table, member)
    return Diagnosis(kind, member, diffs, _causes(kind, table, diffs, member))


def table_json(table: Optional[Table], diagnosis: Optional[Diagnosis]) -> Optional[Dict]:
    """{"student": [row, ...], "reference": [row, ...], "differences": [...], "causes": [...]}
    for the --json result (docs/checking.md), or None without a table.  "causes" are the
    sentences the level (a) check's cause joins with "; " (each kind of mistake once), so a
    report can show them one by one."""
    if table is None or diagnosis is None:
        return None
    return {"student": table.to_json(), "reference": [r.to_json() for r in diagnosis.reference],
            "differences": [d.to_json() for d in diagnosis.differences],
            "causes": list(diagnosis.causes)}

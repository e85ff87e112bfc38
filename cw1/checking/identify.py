"""The DH table a node implements, read off its frames at the readings sent (pure numpy, no ROS).

Observations are (label, q (5,), F (5, 4, 4)[, ...]) tuples: q the arm_joint_1..5 positions
[rad] the checker sent, F the poses base_link -> frame i (i = 1..5) the node published for them
(None when none came: ignored).  For each frame j the link transform ``T_j = F_{j-1}^-1 F_j``
(F_0 = I) is read as a function of the readings:

* **the driver** -- which reading turns it: theta = s * c * q_k for one joint k (sign s = +-1,
  scale c = 1, or pi/180 for readings treated as degrees), none (a fixed row), or several
  (theta = s1 q_k1 + s2 q_k2, k1 = k2 for a reading fed twice; or, when no single rotation fits,
  a transform that depends on two readings);
* **the form** -- standard DH when ``Rz(-theta) T_j`` is the same at every reading and of the form
  ``Rz(theta0) Tz(d) Tx(a) Rx(alpha)`` (the joint rotation on the left, about frame j-1's z);
  else modified (Craig) DH when ``T_j Rz(-theta)`` is the same at every reading and of the form
  ``Rx(alpha) Tx(a) Rz(theta0) Tz(d)`` (the rotation on the right, about frame j's own z); else
  what it is.

Least squares over all readings: the constant part is the mean translation and the rotation
nearest the mean rotation (SVD); its DH parameters are read from it (theta0 from its x axis,
alpha from its rotation, d and a from its translation) and the residual is the largest distance
[m] and angle [rad] between the DH link rebuilt from those parameters and T_j over the readings.
Angles are wrapped to (-pi, pi].

Forms other than the two conventions (:data:`FORMS`):

* ``"no rotation"``: frame j's rotation is the identity at every reading (identity quaternions);
* ``"not rigid"``: frame j's rotation part is not orthonormal with det +1 (1e-4) at some reading;
* ``"fixed"``: T_j is the same at every reading (no joint drives it); parameters read as standard
  DH when that form fits, else as modified, else null;
* ``"millimetres"``: the whole node's lengths are in millimetres -- some origin is farther than
  10 m from base_link (the youBot arm reaches 0.66 m): every length is divided by 1000 before the
  fit and every row gets this form, its convention in :attr:`Row.convention`;
* ``"not DH"``: no DH form fits; the driver kept is the one that makes T_j's turning part
  constant, else the one or two readings T_j depends on (a joint turning about another axis
  than z, two links in one frame), else none;
* ``"no frames"``: no finite frames came for this row.

Near-degenerate cases, the canonical choices:

* a row with a = 0 and alpha = 0 or pi (the joint rotation commutes with the rest: both forms
  fit, the second with the sign reversed when alpha = pi) is read as **standard** DH, the
  preferred form (:attr:`Row.both_forms` says so); a modified-DH table's row 1 (alpha0 = a0 = 0)
  is therefore standard, its other rows modified;
* theta0 is read from frame j's x axis, so with alpha = 0 and a = 0 (frame j on frame j-1's z
  axis) it is the student's own x direction, which the next row's theta absorbs; a is signed
  (a < 0 is an x axis pointing away from the next axis);
* candidates are tried in a fixed order (the row's own joint with +1, with -1, the same as
  degrees, the same reading fed twice (theta = 2 q), no joint, the other joints, the other joints as degrees, then -- when T_j depends on
  two readings through first harmonics (a least-squares test) -- that pair) and the first
  whose DH residual is within POS_TOL (5e-4 m) and ANG_TOL (2e-3 rad) wins, standard before
  modified; when none does, the row is "not DH".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations
from typing import Dict, List, Optional, Tuple

import numpy as np

from cw1.models import JOINT_NAMES
from .tolerances import ANG_TOL, POS_TOL

__all__ = ["FORMS", "DEGREES", "MILLIMETRES_REACH", "RIGID_FRAME_TOL", "Row", "Table", "identify_table"]

#: The forms a row can have.
FORMS = ("standard", "modified", "fixed", "no rotation", "not rigid", "millimetres", "not DH", "no frames")
#: The scale of a reading treated as degrees (theta = radians(q)).
DEGREES = math.pi / 180.0
#: An origin farther than this from base_link [m] means the node's lengths are millimetres.
MILLIMETRES_REACH = 10.0
#: Largest |R^T R - I| (and |det R - 1|) of a frame's rotation part that counts as rigid.
RIGID_FRAME_TOL = 1e-4



@dataclass(frozen=True)
class Row:
    """One row of the identified table.

    row: 1..5 (frame ``row``); joints: 0-based indices of the readings that drive it (() none);
    signs: their signs (+1 / -1); scale: 1, or DEGREES for readings treated as degrees; form: one
    of :data:`FORMS`; convention: "standard" or "modified" when a DH form fits (also for a fixed
    or a millimetres row), else ""; a, d [m] and alpha, theta [rad] (theta the constant offset:
    theta = theta + sum(s_k * scale * q_k)), None when not defined; position [m] and angle [rad]:
    the residual (largest over the readings; nan when not defined); both_forms: standard and
    modified fit alike (a = 0, alpha = 0 or pi); readings: how many readings were used.
    """

    row: int
    joints: Tuple[int, ...]
    signs: Tuple[int, ...]
    scale: float
    form: str
    convention: str
    a: Optional[float]
    alpha: Optional[float]
    d: Optional[float]
    theta: Optional[float]
    position: float
    angle: float
    both_forms: bool = False
    readings: int = 0

    @property
    def joint(self) -> Optional[str]:
        """"arm_joint_k", None when no joint drives the row, or "several"."""
        if not self.joints:
            return None
        if len(self.joints) > 1:
            return "several"
        return JOINT_NAMES[self.joints[0]]

    @property
    def sign(self) -> int:
        """+1 or -1 (the first joint's for several), 0 when no joint drives the row."""
        return int(self.signs[0]) if self.signs else 0

    @property
    def dh(self) -> bool:
        """Parameters read in a DH convention (standard, modified, fixed or millimetres rows)."""
        return self.convention in ("standard", "modified")

    def to_json(self) -> Dict:
        """{"row", "joint", "sign", "form", "a", "alpha", "d", "theta", "residual": {"position",
        "angle"}, "scale"} with plain floats (null for undefined values)."""
        return {"row": int(self.row), "joint": self.joint, "sign": self.sign, "form": self.form,
                "a": _num(self.a), "alpha": _num(self.alpha), "d": _num(self.d), "theta": _num(self.theta),
                "residual": {"position": _num(self.position), "angle": _num(self.angle)},
                "scale": float(self.scale)}


def _num(v) -> Optional[float]:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


@dataclass(frozen=True)
class Table:
    """The table a node implements: its five rows (:class:`Row`), the unit its lengths came in
    (1 for metres, 0.001 for millimetres: the lengths of the rows are always metres) and the
    number of readings with frames."""

    rows: Tuple[Row, ...]
    unit: float
    readings: int

    def to_json(self) -> List[Dict]:
        return [r.to_json() for r in self.rows]

    @property
    def convention(self) -> str:
        """"modified" when some row is modified DH and none is standard-only, "standard" when every
        DH row reads as standard, "" otherwise (mixed, or no DH row)."""
        conv = [r for r in self.rows if r.dh]
        if conv and all(r.convention == "modified" or r.both_forms for r in conv) and \
                any(r.convention == "modified" for r in conv):
            return "modified"
        if conv and all(r.convention == "standard" for r in conv):
            return "standard"
        return ""


# --------------------------------------------------------------------------------------------
# batched rigid-body helpers
# --------------------------------------------------------------------------------------------
def _rotation_angles(R) -> np.ndarray:
    """Rotation angles [rad] in [0, pi] of (..., 3, 3) rotations, accurate at 0 and pi."""
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    v = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    return np.arctan2(0.5 * np.linalg.norm(v, axis=-1), 0.5 * (tr - 1.0))


def _project_rotation(M) -> np.ndarray:
    U, _, Vt = np.linalg.svd(M)
    D = np.eye(3)
    D[2, 2] = 1.0 if np.linalg.det(U @ Vt) > 0 else -1.0
    return U @ D @ Vt


def _inverse(F) -> np.ndarray:
    """Inverses of (N, 4, 4) poses (rigid ones by transposition, others by the pseudo-inverse)."""
    R = F[:, :3, :3]
    err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
    out = np.empty_like(F)
    rigid = err <= RIGID_FRAME_TOL
    Rt = np.transpose(R, (0, 2, 1))
    out[:, :3, :3] = Rt
    out[:, :3, 3] = -np.einsum("nij,nj->ni", Rt, F[:, :3, 3])
    out[:, 3] = (0.0, 0.0, 0.0, 1.0)
    if not rigid.all():
        bad = ~rigid
        out[bad] = np.linalg.pinv(F[bad])       # a singular "pose" (all zeros) has no inverse
    return out


def _left(T, theta) -> np.ndarray:
    """Rz(-theta) T for (N, 4, 4) T and (N,) theta."""
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    C = T.copy()
    C[:, 0, :] = c * T[:, 0, :] + s * T[:, 1, :]
    C[:, 1, :] = -s * T[:, 0, :] + c * T[:, 1, :]
    return C


def _right(T, theta) -> np.ndarray:
    """T Rz(-theta) for (N, 4, 4) T and (N,) theta."""
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    C = T.copy()
    C[:, :, 0] = c * T[:, :, 0] - s * T[:, :, 1]
    C[:, :, 1] = s * T[:, :, 0] + c * T[:, :, 1]
    return C


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _wrap(a: float) -> float:
    """a [rad] wrapped to (-pi, pi] (urdf_dh.wrap_angle for one float, without numpy)."""
    return math.pi - ((math.pi - float(a)) % (2.0 * math.pi))


def _standard_params(M) -> Tuple[float, float, float, float, np.ndarray]:
    """(a, alpha, d, theta0, rebuilt M) of a constant part read as Rz(theta0) Tz(d) Tx(a) Rx(alpha)."""
    th = math.atan2(M[1, 0], M[0, 0])
    al = math.atan2(M[2, 1], M[2, 2])
    d = float(M[2, 3])
    a = float(M[0, 3] * math.cos(th) + M[1, 3] * math.sin(th))
    out = np.eye(4)
    out[:3, :3] = _rz(th) @ _rx(al)
    out[:3, 3] = (a * math.cos(th), a * math.sin(th), d)
    return a, _wrap(al), d, _wrap(th), out


def _modified_params(M) -> Tuple[float, float, float, float, np.ndarray]:
    """(a, alpha, d, theta0, rebuilt M) of a constant part read as Rx(alpha) Tx(a) Rz(theta0) Tz(d)."""
    al = math.atan2(-M[1, 2], M[2, 2])
    th = math.atan2(-M[0, 1], M[0, 0])
    a = float(M[0, 3])
    d = float(-M[1, 3] * math.sin(al) + M[2, 3] * math.cos(al))
    out = np.eye(4)
    out[:3, :3] = _rx(al) @ _rz(th)
    out[:3, 3] = (a, -d * math.sin(al), d * math.cos(al))
    return a, _wrap(al), d, _wrap(th), out


def _mean(C) -> np.ndarray:
    M = np.eye(4)
    M[:3, 3] = C[:, :3, 3].mean(axis=0)
    M[:3, :3] = _project_rotation(C[:, :3, :3].mean(axis=0))
    return M


def _residual(C, M) -> Tuple[float, float]:
    """Largest (distance [m], angle [rad]) of the C_r from M."""
    pos = float(np.max(np.linalg.norm(C[:, :3, 3] - M[:3, 3], axis=1)))
    ang = float(np.max(_rotation_angles(np.einsum("ji,njk->nik", M[:3, :3], C[:, :3, :3]))))
    return pos, ang


def _score(res) -> float:
    return max(res[0] / POS_TOL, res[1] / ANG_TOL)


@dataclass
class _Fit:
    joints: Tuple[int, ...]
    signs: Tuple[int, ...]
    scale: float
    convention: str
    params: Tuple[float, float, float, float]
    residual: Tuple[float, float]          # of the DH form
    free: Tuple[float, float]              # of the constant part itself (any rigid transform)


def _fit(T, theta, side) -> Tuple[Tuple[float, float, float, float], Tuple[float, float], Tuple[float, float]]:
    C = _left(T, theta) if side == "standard" else _right(T, theta)
    M = _mean(C)
    a, al, d, th, rebuilt = (_standard_params if side == "standard" else _modified_params)(M)
    return (a, al, d, th), _residual(C, rebuilt), _residual(C, M)


def _drivers(j, n_joints=5):
    """(joints, signs, scale) candidates in the order they are tried (see the module doc)."""
    out = [((j,), (1,), 1.0), ((j,), (-1,), 1.0), ((j,), (1,), DEGREES), ((j,), (-1,), DEGREES),
           ((j, j), (1, 1), 1.0), ((j, j), (-1, -1), 1.0), ((), (), 1.0)]
    for k in range(n_joints):
        if k != j:
            out += [((k,), (1,), 1.0), ((k,), (-1,), 1.0)]
    for k in range(n_joints):
        if k != j:
            out += [((k,), (1,), DEGREES), ((k,), (-1,), DEGREES)]
    return out


def _theta(Q, joints, signs, scale) -> np.ndarray:
    th = np.zeros(len(Q))
    for k, s in zip(joints, signs):
        th = th + s * scale * Q[:, k]
    return th


def _depends_on(T, Q) -> Optional[Tuple[int, ...]]:
    """The fewest readings (one, else two: (k,) or (ka, kb)) that T depends on through first
    harmonics -- entries in the span of {1, cos q_k, sin q_k}, or of {1, cos, sin}(q_ka) x
    {1, cos, sin}(q_kb), what a rotation about any fixed axis, or two of them composed, gives --
    by least squares within the tolerances; None when there is no such set (or too few readings)."""
    if len(Q) < 12:
        return None
    y = np.concatenate([T[:, :3, :3].reshape(len(T), 9) / ANG_TOL, T[:, :3, 3] / POS_TOL], axis=1)
    one = np.ones(len(Q))
    harmonics = [np.stack([one, np.cos(Q[:, k]), np.sin(Q[:, k])], 1) for k in range(Q.shape[1])]
    for size in (1, 2):
        best = None
        for ks in combinations(range(Q.shape[1]), size):
            X = harmonics[ks[0]]
            if size == 2:
                X = (X[:, :, None] * harmonics[ks[1]][:, None, :]).reshape(len(Q), 9)
            coef = np.linalg.lstsq(X, y, rcond=None)[0]
            err = float(np.max(np.abs(X @ coef - y)))
            if err <= 1.0 and (best is None or err < best[0]):
                best = (err, ks)
        if best is not None:
            return best[1]
    return None


def _row(j, T, Q, absolute, unit) -> Row:
    n = len(T)
    R = absolute[:, :3, :3]
    ortho = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(R)
    nan = float("nan")

    def other(form, joints=(), signs=(), res=(nan, nan)):
        return Row(j + 1, tuple(joints), tuple(int(s) for s in signs), 1.0, form, "", None, None, None, None,
                   float(res[0]), float(res[1]), False, n)

    if np.max(ortho) > RIGID_FRAME_TOL or np.max(np.abs(det - 1.0)) > RIGID_FRAME_TOL:
        return other("not rigid")
    moving = n >= 2 and float(np.max(np.ptp(Q, axis=0))) > 10 * ANG_TOL
    if moving and float(np.max(_rotation_angles(R))) <= ANG_TOL:
        return other("no rotation")
    best = None
    tried = []
    pair = None
    for stage in ("single", "pair"):
        if stage == "pair":
            # only the pair of readings T depends on (if any) is tried with its four sign pairs
            pair = _depends_on(T, Q)
            if pair is None or len(pair) == 1:     # one reading: its candidates were tried above
                break
        drivers = _drivers(j) if stage == "single" else [
            (pair, (sa, sb), 1.0) for sa in (1, -1) for sb in (1, -1)]
        for joints, signs, scale in drivers:
            theta = _theta(Q, joints, signs, scale)
            for side in ("standard", "modified"):
                params, res, free = _fit(T, theta, side)
                fit = _Fit(joints, signs, scale, side, params, res, free)
                tried.append(fit)
                if _score(res) <= 1.0:
                    best = fit
                    break
            if best is not None:
                break
        if best is not None:
            break
    if best is not None:
        other_side = "modified" if best.convention == "standard" else "standard"
        theta = _theta(Q, best.joints, best.signs, best.scale)
        both = any(_score(_fit(T, sign * theta, other_side)[1]) <= 1.0 for sign in (1.0, -1.0))
        if not best.joints:
            form = "fixed"
        elif unit != 1.0:
            form = "millimetres"
        else:
            form = best.convention
        a, al, d, th = best.params
        return Row(j + 1, best.joints, tuple(int(s) for s in best.signs), best.scale, form, best.convention,
                   a, al, d, th, best.residual[0], best.residual[1], bool(both and best.convention == "standard"), n)
    # no DH form: a driver that makes the turning part constant, else two readings, else nothing
    free = min(tried, key=lambda f: _score(f.free))
    if _score(free.free) <= 1.0 and free.joints:
        return other("not DH", free.joints, free.signs, free.free)
    if pair is not None:
        return other("not DH", pair, (1,) * len(pair))
    best_res = min(tried, key=lambda f: _score(f.residual)).residual
    return other("not DH", res=best_res)


def identify_table(observations) -> Table:
    """The table (:class:`Table`) the frames of ``observations`` implement (see the module doc).

    observations: (label, q (5,), F (5, 4, 4) or None[, ...]) tuples, q [rad], F base_link ->
    frame i [m].  Readings whose frames are not all finite are left out of the rows they touch.
    ValueError when no observation has frames.
    """
    Q, F = [], []
    for o in observations:
        if o[2] is None:
            continue
        F.append(np.asarray(o[2], dtype=float))
        Q.append(np.asarray(o[1], dtype=float))
    if not F:
        raise ValueError("identify_table: no observation has frames")
    Q = np.array(Q)
    F = np.array(F)
    if F.shape[1:] != (5, 4, 4) or Q.shape[1:] != (5,):
        raise ValueError("identify_table: expected q of shape (5,) and frames of shape (5, 4, 4), got %s and %s"
                         % (Q.shape[1:], F.shape[1:]))
    with np.errstate(all="ignore"):             # hostile frames (1e300, zeros) give inf and nan, not warnings
        return _identify(Q, F)


def _identify(Q, F) -> Table:
    finite = np.isfinite(F).all(axis=(2, 3))                     # (N, 5)
    origins = F[:, :, :3, 3][finite]
    unit = 1.0
    if origins.size and float(np.max(np.linalg.norm(origins, axis=1))) > MILLIMETRES_REACH:
        unit = 0.001
        F = F.copy()
        F[:, :, :3, 3] *= unit
    rows = []
    prev = np.broadcast_to(np.eye(4), (len(F), 4, 4))
    prev_ok = np.ones(len(F), dtype=bool)
    for j in range(5):
        ok = prev_ok & finite[:, j]
        if not ok.any():
            nan = float("nan")
            rows.append(Row(j + 1, (), (), 1.0, "no frames", "", None, None, None, None, nan, nan, False, 0))
        else:
            T = _inverse(np.ascontiguousarray(prev[ok])) @ F[ok, j]
            rows.append(_row(j, T, Q[ok], F[ok, j], unit))
        prev, prev_ok = F[:, j], finite[:, j]
    return Table(tuple(rows), unit, len(F))

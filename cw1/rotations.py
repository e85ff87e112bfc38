"""Conversions between rotation representations (pure Python + numpy, no ROS).

Conventions (used by every function in this module):

* Quaternion ``q = (x, y, z, w)``: vector part first, scalar last, the order of
  ``geometry_msgs/Quaternion`` and of ``scipy.spatial.transform.Rotation``.
  Hamilton product; ``q`` and ``-q`` are the same rotation.  Inputs may have any
  finite non-zero norm and are normalised; quaternions returned are unit and
  canonical: ``w >= 0``, and when ``w == 0`` (a half turn) the first non-zero
  of ``x, y, z`` is positive.
* Rotation matrix ``R = aR_b``: 3x3, row-major when given as 9 numbers
  ``(R11, R12, R13, R21, ..., R33)``.  It maps coordinates in frame b to frame
  a (``p_a = R @ p_b``): its columns are b's axes expressed in a.  It must be a
  proper rotation: orthonormal within ``ORTHONORMAL_TOL`` and ``det > 0``.
* Z-Y-X Euler angles ``(x, y, z)`` in radians: ``R = Rz(z) @ Ry(y) @ Rx(x)``
  (yaw z about the fixed z axis applied last, equivalently intrinsic z, then the
  new y, then the newest x).  Returned ranges: x and z in [-pi, pi],
  y in [-pi/2, pi/2].  At gimbal lock (y = +-pi/2) only ``z - x`` (y = +pi/2)
  or ``z + x`` (y = -pi/2) is defined: x is reported as 0.
* Rotation vector ``theta * k`` (radians, k a unit axis) with theta in [0, pi],
  so q and -q give the same vector.  At theta = pi exactly both ``pi * k`` and
  ``-pi * k`` describe the rotation; the one returned has its first non-zero
  component positive (it comes from the canonical quaternion above).

Every function accepts one input (a sequence or an array of shape (4,), (3,),
(9,) or (3, 3)) or a batch as a numpy array with a leading axis of length N
((N, 4), (N, 3), (N, 9) or (N, 3, 3)); batches are converted without a Python
loop over N.  One input is computed with ``math`` on Python floats (a few
microseconds per call), a batch with numpy.  Both paths share the validators
and apply the same formulas, branches and thresholds (the rare rows of a batch
that need an exact check or the C library's argument reduction, rotation
vectors of a half turn or of more than 2^20 rad, take the one-input path).

Invalid input raises ``ValueError`` with a message naming the problem; batch
messages also name the first offending row.
"""
import math
from fractions import Fraction

import numpy as np

__all__ = [
    "ORTHONORMAL_TOL",
    "GIMBAL_LOCK_TOL",
    "check_quaternion",
    "check_rotation_matrix",
    "check_zyx",
    "check_rotvec",
    "quat_to_matrix",
    "quat_to_zyx",
    "quat_to_rotvec",
    "matrix_to_quat",
    "matrix_to_zyx",
    "zyx_to_quat",
    "zyx_to_matrix",
    "rotvec_to_quat",
    "rotvec_to_matrix",
]

#: A matrix is accepted as a rotation when max |R^T R - I| <= ORTHONORMAL_TOL.
ORTHONORMAL_TOL = 1e-6

#: Gimbal-lock branch of quat_to_zyx: taken when the half-angle pair that
#: carries z + x (or z - x) has norm <= GIMBAL_LOCK_TOL for a unit quaternion,
#: i.e. the pitch is within about 1.4e-15 rad of +-pi/2 (rounding level).
#: Dropping that pair then changes the matrix by less than 4e-15.
GIMBAL_LOCK_TOL = 1e-15

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi

# Squared norms inside (_SAFE_LO, _SAFE_HI) need no rescaling: the squares of
# the components neither overflow nor lose accuracy to underflow.
_SAFE_LO = 1e-280
_SAFE_HI = 1e280

# Below this |v| / w (rotation angle ~ 2e-6 rad) the rotation-vector scale
# 2 atan2(|v|, w) / |v| is taken from its series 2/w (1 - (|v|/w)^2 / 3); the
# next term is below 1e-24 relative.
_SMALL_RATIO = 1e-6
# Below this angle sin(theta/2)/theta is taken from 1/2 - theta^2/48
# (next term theta^4/3840 < 3e-20).
_SMALL_ANGLE = 1e-4

# Rotation vectors: |v| <= pi exactly.  Rounding theta * k can put the norm of the three floats a
# few ulp past pi when theta is pi or within a few ulp of it (a half turn about a skew axis).  A
# vector whose rounded squared norm is below _PI2_SAFE is certainly within pi (the rounding of a sum
# of three squares is below 3 * 2^-53 relative); the others are checked exactly (_within_pi).
_PI2 = Fraction(_PI) ** 2
_PI2_SAFE = _PI * _PI * (1.0 - 2.0 ** -50)
_SHRINK = 1.0 - 2.0 ** -52              # x * _SHRINK is x less one or two ulp (x normal)

# Quaternions of rotation vectors: |v| is found with powers-of-two scaling when the squares
# overflow (exact, so the same float on every platform), and sin/cos of |v| / 2 past _HUGE_ANGLE
# come from the C library (math), whose argument reduction is exact, in the batch path too.
_UNSCALE = 2.0 ** -600
_RESCALE_HALF = 2.0 ** 599              # sqrt of the scaled squares times this: |v| / 2
_HUGE_ANGLE = 2.0 ** 20                 # rad

_MSG_Q_NONFINITE = "quaternion has non-finite components"
_MSG_Q_ZERO = "quaternion has zero norm"
_MSG_R_NONFINITE = "rotation matrix has non-finite entries"


# ---------------------------------------------------------------------------
# Input conversion helpers
# ---------------------------------------------------------------------------

def _as_float_array(value, what):
    """np.asarray(value, float) with a ValueError naming `what` on failure."""
    if isinstance(value, np.ndarray) and value.dtype.kind == "c":
        raise ValueError(f"{what} must be real numbers, got complex dtype")
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be numbers: {exc}") from None


def _floats(seq, n):
    """The n elements of a list/tuple as Python floats, or None if it is not n numbers."""
    if len(seq) != n:
        return None
    try:
        return [float(v) for v in seq]
    except (TypeError, ValueError):
        return None


def _row(i):
    return f" at row {i}"


# ---------------------------------------------------------------------------
# Quaternion validation (the one validator: check_quaternion)
# ---------------------------------------------------------------------------

def _unit_quat4(x, y, z, w):
    """Validate and normalise one quaternion given as four Python floats."""
    n2 = x * x + y * y + z * z + w * w
    if not _SAFE_LO < n2 < _SAFE_HI:
        # Rare: non-finite, zero, or so small/large that the squares under- or
        # overflow.  Divide by the largest |component| first.
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z) and math.isfinite(w)):
            raise ValueError(f"{_MSG_Q_NONFINITE}: ({x!r}, {y!r}, {z!r}, {w!r})")
        m = max(abs(x), abs(y), abs(z), abs(w))
        if m == 0.0:
            raise ValueError(_MSG_Q_ZERO)
        x, y, z, w = x / m, y / m, z / m, w / m
        n2 = x * x + y * y + z * z + w * w
    n = math.sqrt(n2)
    return x / n, y / n, z / n, w / n


def _unit_quat_batch(a):
    """Validate and normalise an (N, 4) float array.

    Returns a new component-major (4, N) array (rows x, y, z, w), the layout
    all batch formulas below work on.
    """
    qt = a.T.copy()
    x, y, z, w = qt
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        n2 = x * x + y * y + z * z + w * w
        ok = (n2 > _SAFE_LO) & (n2 < _SAFE_HI)     # (numpy 1.17 warns on comparing NaN)
    if not ok.all():
        bad = np.flatnonzero(~ok)
        sub = qt[:, bad]
        finite = np.isfinite(sub).all(axis=0)
        if not finite.all():
            i = bad[np.argmin(finite)]
            raise ValueError(f"{_MSG_Q_NONFINITE}{_row(i)}: {tuple(a[i].tolist())}")
        m = np.abs(sub).max(axis=0)
        if (m == 0.0).any():
            raise ValueError(_MSG_Q_ZERO + _row(bad[np.argmin(m)]))
        sub /= m
        qt[:, bad] = sub
        n2[bad] = np.einsum("ij,ij->j", sub, sub)
    qt /= np.sqrt(n2)
    return qt


def _quaternion_input(q):
    """Validated unit quaternion(s): a 4-tuple of floats for one, a (4, N) array for a batch."""
    t = type(q)
    if t is tuple or t is list:
        f = _floats(q, 4)
        if f is not None:
            return _unit_quat4(*f)
    elif t is np.ndarray and q.shape == (4,) and q.dtype.kind in "fiu":
        return _unit_quat4(*q.tolist())
    a = _as_float_array(q, "quaternion")
    if a.ndim == 1:
        if a.shape[0] != 4:
            raise ValueError(f"quaternion must have 4 components, got {a.shape[0]}")
        return _unit_quat4(*a.tolist())
    if a.ndim == 2:
        if a.shape[1] != 4:
            raise ValueError(
                f"quaternion must have 4 components, got {a.shape[1]} (array of shape {a.shape})")
        return _unit_quat_batch(a)
    raise ValueError(f"quaternion array must have shape (4,) or (N, 4), got {a.shape}")


def check_quaternion(q):
    """Validate quaternion(s) (x, y, z, w) and return them normalised.

    q: 4 numbers, or an array of shape (N, 4).  Every component must be finite
    and at least one non-zero; any scale is accepted (the quaternion is divided
    by its largest |component| first when its squared norm would under- or
    overflow, so even subnormal or 1e300-sized inputs normalise exactly).  Only
    an all-zero quaternion is rejected.  The sign is kept (no canonicalisation).

    Returns a float array of shape (4,) or (N, 4) of unit quaternions.
    Raises ValueError: wrong number of components or shape, non-finite
    components, zero norm.
    """
    u = _quaternion_input(q)
    return np.array(u) if type(u) is tuple else _rows(u)


def _rows(vt):
    """Component-major (k, N) -> the (N, k) C-ordered array returned to callers."""
    return np.ascontiguousarray(vt.T)


def _matrices(mt):
    """Component-major (9, N) row-major entries -> (N, 3, 3) C-ordered array."""
    return np.ascontiguousarray(mt.T).reshape(-1, 3, 3)


def _canon4(x, y, z, w):
    """Canonical sign: w > 0, or w == 0 and the first non-zero of x, y, z positive."""
    if w > 0.0:
        return x, y, z, w
    if w < 0.0 or x < 0.0 or (x == 0.0 and (y < 0.0 or (y == 0.0 and z < 0.0))):
        return -x, -y, -z, -w
    return x, y, z, w


def _canon_batch(qt):
    """_canon4 for a component-major (4, N) array, in place; returns qt."""
    x, y, z, w = qt
    neg = w < 0.0
    tie = np.flatnonzero(w == 0.0)
    if tie.size:
        x, y, z = x[tie], y[tie], z[tie]
        neg[tie] = (x < 0.0) | ((x == 0.0) & ((y < 0.0) | ((y == 0.0) & (z < 0.0))))
    np.negative(qt, out=qt, where=neg)
    return qt


# ---------------------------------------------------------------------------
# Rotation-matrix validation (the one validator: check_rotation_matrix)
# ---------------------------------------------------------------------------

def _not_orthonormal(err, where=""):
    return ValueError(
        f"rotation matrix{where} is not orthonormal "
        f"(max |R^T R - I| = {err:.1e} > {ORTHONORMAL_TOL:.0e})")


def _check_matrix9(a, b, c, d, e, f, g, h, i):
    """Validate one row-major matrix given as nine Python floats; returns them."""
    tol = ORTHONORMAL_TOL
    # R^T R - I from the column dot products (symmetric: six entries).
    e00 = a * a + d * d + g * g - 1.0
    e11 = b * b + e * e + h * h - 1.0
    e22 = c * c + f * f + i * i - 1.0
    e01 = a * b + d * e + g * h
    e02 = a * c + d * f + g * i
    e12 = b * c + e * f + h * i
    if not (abs(e00) <= tol and abs(e11) <= tol and abs(e22) <= tol
            and abs(e01) <= tol and abs(e02) <= tol and abs(e12) <= tol):
        if not all(math.isfinite(v) for v in (a, b, c, d, e, f, g, h, i)):
            raise ValueError(_MSG_R_NONFINITE)
        raise _not_orthonormal(max(abs(e00), abs(e11), abs(e22), abs(e01), abs(e02), abs(e12)))
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if det < 0.0:
        raise ValueError(f"rotation matrix is a reflection (det = {det:.6g})")
    return a, b, c, d, e, f, g, h, i


def _check_matrix_batch(m):
    """Validate an (N, 3, 3) float array; returns its component-major (9, N) entries."""
    mt = np.ascontiguousarray(m.reshape(-1, 9).T)
    a, b, c, d, e, f, g, h, i = mt
    with np.errstate(all="ignore"):     # inf/nan/huge entries are reported below
        err = np.abs(a * a + d * d + g * g - 1.0)
        for dev in (b * b + e * e + h * h - 1.0, c * c + f * f + i * i - 1.0,
                    a * b + d * e + g * h, a * c + d * f + g * i, b * c + e * f + h * i):
            np.maximum(err, np.abs(dev), out=err)
        bad = np.flatnonzero(~(err <= ORTHONORMAL_TOL))
    if bad.size:
        k = bad[0]
        if not np.isfinite(mt[:, k]).all():
            raise ValueError(_MSG_R_NONFINITE + _row(k))
        raise _not_orthonormal(err[k], _row(k))
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    bad = np.flatnonzero(det < 0.0)
    if bad.size:
        raise ValueError(f"rotation matrix{_row(bad[0])} is a reflection (det = {det[bad[0]]:.6g})")
    return mt


def _matrix_input(r):
    """Validated matrix/matrices: a 9-tuple of floats (row-major) for one, (9, N) for a batch."""
    t = type(r)
    if t is tuple or t is list:
        f = _floats(r, 9)
        if f is not None:
            return _check_matrix9(*f)
    elif t is np.ndarray and r.dtype.kind in "fiu" and r.shape in ((9,), (3, 3)):
        return _check_matrix9(*r.ravel().tolist())
    m = _as_float_array(r, "rotation matrix")
    if m.ndim == 1:
        if m.shape[0] != 9:
            raise ValueError(f"rotation matrix: expected 9 numbers, got {m.shape[0]}")
        return _check_matrix9(*m.tolist())
    if m.shape == (3, 3):
        return _check_matrix9(*m.ravel().tolist())
    if m.ndim == 2:
        if m.shape[1] != 9:
            raise ValueError(
                f"rotation matrix: expected 9 numbers, got {m.shape[1]} (array of shape {m.shape})")
        return _check_matrix_batch(m.reshape(-1, 3, 3))
    if m.ndim == 3 and m.shape[1:] == (3, 3):
        return _check_matrix_batch(m)
    raise ValueError(
        "rotation matrix: expected 9 numbers, a 3x3 array, or an (N, 9) or (N, 3, 3) array, "
        f"got shape {m.shape}")


def check_rotation_matrix(R):
    """Validate rotation matrix/matrices and return them as float arrays.

    R: 9 numbers row-major (R11, R12, R13, R21, ..., R33) or a 3x3 array, or a
    batch of shape (N, 9) or (N, 3, 3).  Each matrix must have finite entries,
    be orthonormal within ORTHONORMAL_TOL (max |R^T R - I| <= 1e-6) and have
    det > 0 (not a reflection).  The matrices are returned as given (not
    re-orthonormalised), with shape (3, 3) or (N, 3, 3).

    Raises ValueError naming the problem: wrong count ("expected 9 numbers, got
    8"), non-finite entries, "not orthonormal (max |R^T R - I| = ... > 1e-06)",
    "is a reflection (det = -1)".
    """
    v = _matrix_input(R)
    return np.array(v).reshape(3, 3) if type(v) is tuple else _matrices(v)


# ---------------------------------------------------------------------------
# 3-vector validation (Euler angles and rotation vectors)
# ---------------------------------------------------------------------------

def _vector3_input(v, what):
    """Validated 3-vector(s): a 3-tuple of floats for one, a (3, N) array for a batch."""
    t = type(v)
    f = None
    if t is tuple or t is list:
        f = _floats(v, 3)
    elif t is np.ndarray and v.shape == (3,) and v.dtype.kind in "fiu":
        f = v.tolist()
    if f is None:
        a = _as_float_array(v, what)
        if a.ndim == 1:
            if a.shape[0] != 3:
                raise ValueError(f"{what} must have 3 components, got {a.shape[0]}")
            f = a.tolist()
        elif a.ndim == 2:
            if a.shape[1] != 3:
                raise ValueError(
                    f"{what} must have 3 components, got {a.shape[1]} (array of shape {a.shape})")
            if not np.isfinite(a).all():
                i = int(np.flatnonzero(~np.isfinite(a).all(axis=1))[0])
                raise ValueError(f"{what} has non-finite components{_row(i)}: {tuple(a[i].tolist())}")
            return np.ascontiguousarray(a.T)
        else:
            raise ValueError(f"{what} array must have shape (3,) or (N, 3), got {a.shape}")
    x, y, z = f
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f"{what} has non-finite components: ({x!r}, {y!r}, {z!r})")
    return x, y, z


def check_zyx(angles):
    """Validate Z-Y-X Euler angles (x, y, z) in radians, R = Rz(z) Ry(y) Rx(x).

    angles: 3 numbers or an (N, 3) array; any finite values are accepted (no
    range restriction on input).  Returns a float array of shape (3,) or (N, 3).
    Raises ValueError on a wrong shape or non-finite angles.
    """
    v = _vector3_input(angles, "Z-Y-X angles")
    return np.array(v) if type(v) is tuple else _rows(v)


def check_rotvec(v):
    """Validate rotation vector(s) theta * k (radians): 3 numbers or an (N, 3) array.

    Any finite vector is accepted (theta may exceed pi).  Returns a float array
    of shape (3,) or (N, 3).  Raises ValueError on a wrong shape or non-finite
    components.
    """
    u = _vector3_input(v, "rotation vector")
    return np.array(u) if type(u) is tuple else _rows(u)


# ---------------------------------------------------------------------------
# Core formulas: one rotation on floats (suffix _1) and a batch on
# component-major (k, N) arrays (suffix _N); same formulas, same branches.
# ---------------------------------------------------------------------------

def _q2m_1(x, y, z, w):
    """Unit quaternion -> row-major matrix, nine floats."""
    xx, yy, zz = 2.0 * x * x, 2.0 * y * y, 2.0 * z * z
    xy, xz, yz = 2.0 * x * y, 2.0 * x * z, 2.0 * y * z
    wx, wy, wz = 2.0 * w * x, 2.0 * w * y, 2.0 * w * z
    return [1.0 - (yy + zz), xy - wz, xz + wy,
            xy + wz, 1.0 - (xx + zz), yz - wx,
            xz - wy, yz + wx, 1.0 - (xx + yy)]


def _q2m_N(qt):
    x, y, z, w = qt
    xx, yy, zz = 2.0 * x * x, 2.0 * y * y, 2.0 * z * z
    xy, xz, yz = 2.0 * x * y, 2.0 * x * z, 2.0 * y * z
    wx, wy, wz = 2.0 * w * x, 2.0 * w * y, 2.0 * w * z
    out = np.empty((9, qt.shape[1]))
    np.subtract(1.0, yy + zz, out=out[0])
    np.subtract(xy, wz, out=out[1])
    np.add(xz, wy, out=out[2])
    np.add(xy, wz, out=out[3])
    np.subtract(1.0, xx + zz, out=out[4])
    np.subtract(yz, wx, out=out[5])
    np.subtract(xz, wy, out=out[6])
    np.add(yz, wx, out=out[7])
    np.subtract(1.0, xx + yy, out=out[8])
    return out


def _wrap1(a):
    """Angle in [-2 pi, 2 pi] -> [-pi, pi] (the subtraction is exact)."""
    if a > _PI:
        return a - _TWO_PI
    if a < -_PI:
        return a + _TWO_PI
    return a


def _q2zyx_1(x, y, z, w):
    """Unit quaternion (x, y, z, w) -> Z-Y-X angles (X, Y, Z).

    Expanding q = qz(Z) qy(Y) qx(X) with c, s = cos(Y/2), sin(Y/2) gives
      w + y = (c + s) cos((Z - X)/2),   z - x = (c + s) sin((Z - X)/2),
      w - y = (c - s) cos((Z + X)/2),   z + x = (c - s) sin((Z + X)/2),
    with c + s >= 0 and c - s >= 0 for |Y| <= pi/2.  So (Z - X)/2 and
    (Z + X)/2 come from two atan2 of quaternion components, which stay well
    conditioned next to gimbal lock, and the pitch from
    atan2(sin Y, cos Y) with sin Y = 2 (w y - x z), cos Y = (c + s)(c - s):
    no asin.  (The same idea underlies Bernardes & Viollet 2022, "Quaternion
    to Euler angles conversion: a direct, general and computationally
    efficient method".)  At gimbal lock one pair vanishes: X is set to 0.
    """
    a, b, c, d = w + y, z - x, w - y, z + x
    hab = math.sqrt(a * a + b * b)
    hcd = math.sqrt(c * c + d * d)
    if hcd <= GIMBAL_LOCK_TOL:          # y = +pi/2: only z - x is defined
        return 0.0, _HALF_PI, _wrap1(2.0 * math.atan2(b, a))
    if hab <= GIMBAL_LOCK_TOL:          # y = -pi/2: only z + x is defined
        return 0.0, -_HALF_PI, _wrap1(2.0 * math.atan2(d, c))
    p = math.atan2(b, a)                # (z - x) / 2
    m = math.atan2(d, c)                # (z + x) / 2
    pitch = math.atan2(2.0 * (w * y - x * z), hab * hcd)
    return _wrap1(m - p), pitch, _wrap1(m + p)


def _wrapN(a):
    np.subtract(a, _TWO_PI, out=a, where=a > _PI)
    np.add(a, _TWO_PI, out=a, where=a < -_PI)
    return a


def _q2zyx_N(qt):
    x, y, z, w = qt
    a, b, c, d = w + y, z - x, w - y, z + x
    hab = np.sqrt(a * a + b * b)
    hcd = np.sqrt(c * c + d * d)
    p = np.arctan2(b, a)
    m = np.arctan2(d, c)
    out = np.empty((3, qt.shape[1]))
    np.subtract(m, p, out=out[0])
    np.arctan2(2.0 * (w * y - x * z), hab * hcd, out=out[1])
    np.add(m, p, out=out[2])
    up = np.flatnonzero(hcd <= GIMBAL_LOCK_TOL)
    if up.size:
        out[0, up] = 0.0
        out[1, up] = _HALF_PI
        out[2, up] = 2.0 * p[up]
    down = np.flatnonzero((hab <= GIMBAL_LOCK_TOL) & (hcd > GIMBAL_LOCK_TOL))
    if down.size:
        out[0, down] = 0.0
        out[1, down] = -_HALF_PI
        out[2, down] = 2.0 * m[down]
    _wrapN(out[0])
    _wrapN(out[2])
    return out


def _within_pi(x, y, z):
    """Rotation vector (three floats) scaled down by ulps until its exact norm is at most _PI.

    _PI, the float nearest pi, is below the real pi.  The test is exact (rational arithmetic on the
    floats); each step takes every component down by one or two ulp, and one to three steps do.
    """
    while Fraction(x) ** 2 + Fraction(y) ** 2 + Fraction(z) ** 2 > _PI2:
        x, y, z = x * _SHRINK, y * _SHRINK, z * _SHRINK
    return x, y, z


def _q2v_1(x, y, z, w):
    """Canonical (w >= 0) unit quaternion -> rotation vector, three floats, |v| <= _PI exactly."""
    n = math.sqrt(x * x + y * y + z * z)
    if n < _SMALL_RATIO * w:
        r = n / w
        s = 2.0 / w * (1.0 - r * r / 3.0)
        return s * x, s * y, s * z
    s = 2.0 * math.atan2(n, w) / n
    vx, vy, vz = s * x, s * y, s * z
    if vx * vx + vy * vy + vz * vz > _PI2_SAFE:
        return _within_pi(vx, vy, vz)
    return vx, vy, vz


def _q2v_N(qt):
    x, y, z, w = qt
    n = np.sqrt(x * x + y * y + z * z)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = 2.0 * np.arctan2(n, w) / n
    small = np.flatnonzero(n < _SMALL_RATIO * w)
    if small.size:
        r = n[small] / w[small]
        s[small] = 2.0 / w[small] * (1.0 - r * r / 3.0)
    vt = qt[:3] * s
    vx, vy, vz = vt
    for i in np.flatnonzero(vx * vx + vy * vy + vz * vz > _PI2_SAFE).tolist():     # half turns
        vt[:, i] = _within_pi(*vt[:, i].tolist())
    return vt


def _m2q_1(a, b, c, d, e, f, g, h, i):
    """Row-major matrix -> canonical unit quaternion (Shepperd's method)."""
    t = a + e + i
    if t >= a and t >= e and t >= i:
        w = 0.5 * math.sqrt(1.0 + t)
        k = 0.25 / w
        x, y, z = (h - f) * k, (c - g) * k, (d - b) * k
    elif a >= e and a >= i:
        x = 0.5 * math.sqrt(1.0 + a - e - i)
        k = 0.25 / x
        w, y, z = (h - f) * k, (b + d) * k, (c + g) * k
    elif e >= i:
        y = 0.5 * math.sqrt(1.0 - a + e - i)
        k = 0.25 / y
        w, x, z = (c - g) * k, (b + d) * k, (f + h) * k
    else:
        z = 0.5 * math.sqrt(1.0 - a - e + i)
        k = 0.25 / z
        w, x, y = (d - b) * k, (c + g) * k, (f + h) * k
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return _canon4(x / n, y / n, z / n, w / n)


def _m2q_N(mt):
    a, b, c, d, e, f, g, h, i = mt
    t = a + e + i
    case = np.argmax(np.stack([t, a, e, i]), axis=0)   # first maximum, as in _m2q_1
    qt = np.empty((4, mt.shape[1]))
    x, y, z, w = qt
    j = np.flatnonzero(case == 0)                      # trace largest: w from the root
    if j.size:
        r = 0.5 * np.sqrt(1.0 + t[j])
        k = 0.25 / r
        x[j], y[j], z[j], w[j] = (h[j] - f[j]) * k, (c[j] - g[j]) * k, (d[j] - b[j]) * k, r
    j = np.flatnonzero(case == 1)                      # R11 largest: x from the root
    if j.size:
        r = 0.5 * np.sqrt(1.0 + a[j] - e[j] - i[j])
        k = 0.25 / r
        x[j], y[j], z[j], w[j] = r, (b[j] + d[j]) * k, (c[j] + g[j]) * k, (h[j] - f[j]) * k
    j = np.flatnonzero(case == 2)                      # R22 largest: y from the root
    if j.size:
        r = 0.5 * np.sqrt(1.0 - a[j] + e[j] - i[j])
        k = 0.25 / r
        x[j], y[j], z[j], w[j] = (b[j] + d[j]) * k, r, (f[j] + h[j]) * k, (c[j] - g[j]) * k
    j = np.flatnonzero(case == 3)                      # R33 largest: z from the root
    if j.size:
        r = 0.5 * np.sqrt(1.0 - a[j] - e[j] + i[j])
        k = 0.25 / r
        x[j], y[j], z[j], w[j] = (c[j] + g[j]) * k, (f[j] + h[j]) * k, r, (d[j] - b[j]) * k
    qt /= np.sqrt(x * x + y * y + z * z + w * w)
    return _canon_batch(qt)


def _zyx2q_1(ax, ay, az):
    cx, sx = math.cos(0.5 * ax), math.sin(0.5 * ax)
    cy, sy = math.cos(0.5 * ay), math.sin(0.5 * ay)
    cz, sz = math.cos(0.5 * az), math.sin(0.5 * az)
    return _canon4(cz * cy * sx - sz * sy * cx,
                   cz * sy * cx + sz * cy * sx,
                   sz * cy * cx - cz * sy * sx,
                   cz * cy * cx + sz * sy * sx)


def _zyx2q_N(vt):
    c, s = np.cos(0.5 * vt), np.sin(0.5 * vt)
    cx, cy, cz = c
    sx, sy, sz = s
    qt = np.empty((4, vt.shape[1]))
    qt[0] = cz * cy * sx - sz * sy * cx
    qt[1] = cz * sy * cx + sz * cy * sx
    qt[2] = sz * cy * cx - cz * sy * sx
    qt[3] = cz * cy * cx + sz * sy * sx
    return _canon_batch(qt)


def _zyx2m_1(ax, ay, az):
    cx, sx = math.cos(ax), math.sin(ax)
    cy, sy = math.cos(ay), math.sin(ay)
    cz, sz = math.cos(az), math.sin(az)
    return [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx,
            sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx,
            -sy, cy * sx, cy * cx]


def _zyx2m_N(vt):
    c, s = np.cos(vt), np.sin(vt)
    cx, cy, cz = c
    sx, sy, sz = s
    out = np.empty((9, vt.shape[1]))
    out[0] = cz * cy
    out[1] = cz * sy * sx - sz * cx
    out[2] = cz * sy * cx + sz * sx
    out[3] = sz * cy
    out[4] = sz * sy * sx + cz * cx
    out[5] = sz * sy * cx - cz * sx
    np.negative(sy, out=out[6])
    out[7] = cy * sx
    out[8] = cy * cx
    return out


def _v2q_1(x, y, z):
    theta = math.sqrt(x * x + y * y + z * z)
    if theta == math.inf:                           # |v| > ~1.3e154: the squares overflow
        x2, y2, z2 = x * _UNSCALE, y * _UNSCALE, z * _UNSCALE
        h = math.sqrt(x2 * x2 + y2 * y2 + z2 * z2) * _RESCALE_HALF     # theta / 2, finite
        s = 0.5 * (math.sin(h) / h)
        return _canon4(s * x, s * y, s * z, math.cos(h))
    if theta < _SMALL_ANGLE:
        s = 0.5 - theta * theta / 48.0
    else:
        s = math.sin(0.5 * theta) / theta
    return _canon4(s * x, s * y, s * z, math.cos(0.5 * theta))


def _v2q_N(vt):
    x, y, z = vt
    with np.errstate(over="ignore", under="ignore"):
        theta = np.sqrt(x * x + y * y + z * z)
    qt = np.empty((4, vt.shape[1]))
    with np.errstate(divide="ignore", invalid="ignore"):   # theta 0 or inf: replaced below
        s = np.sin(0.5 * theta) / theta
        np.cos(0.5 * theta, out=qt[3])
    small = np.flatnonzero(theta < _SMALL_ANGLE)
    if small.size:
        s[small] = 0.5 - theta[small] ** 2 / 48.0
    np.multiply(vt, s, out=qt[:3])
    # Past _HUGE_ANGLE (the overflowing ones included): the one-vector path, row by row, so that
    # the answer depends on no numpy release's norm or argument reduction (it is canonical already).
    for i in np.flatnonzero(~(theta <= _HUGE_ANGLE)).tolist():
        qt[:, i] = _v2q_1(*vt[:, i].tolist())
    return _canon_batch(qt)


# ---------------------------------------------------------------------------
# Public conversions
# ---------------------------------------------------------------------------

def quat_to_matrix(q):
    """Quaternion(s) (x, y, z, w) -> rotation matrix/matrices aR_b.

    q: any finite non-zero quaternion(s), shape (4,) or (N, 4); normalised
    first.  Returns shape (3, 3) or (N, 3, 3).  q and -q give the same matrix.
    """
    u = _quaternion_input(q)
    if type(u) is tuple:
        return np.array(_q2m_1(*u)).reshape(3, 3)
    return _matrices(_q2m_N(u))


def quat_to_zyx(q):
    """Quaternion(s) (x, y, z, w) -> Z-Y-X Euler angles (x, y, z) in radians.

    R(q) = Rz(z) Ry(y) Rx(x) with x, z in [-pi, pi] and y in [-pi/2, pi/2].
    The angles come from half-angle atan2 forms (no asin), so
    zyx_to_matrix(quat_to_zyx(q)) matches quat_to_matrix(q) to rounding level
    at and near gimbal lock as well.  At gimbal lock (pitch within ~1.4e-15 of
    +-pi/2, see GIMBAL_LOCK_TOL) y is exactly +-pi/2, x = 0 and z carries
    z - x (y = pi/2) or z + x (y = -pi/2).  q and -q give the same angles.

    q: shape (4,) or (N, 4), any finite non-zero scale.  Returns (3,) or (N, 3).
    """
    u = _quaternion_input(q)
    if type(u) is tuple:
        return np.array(_q2zyx_1(*_canon4(*u)))
    return _rows(_q2zyx_N(_canon_batch(u)))


def quat_to_rotvec(q):
    """Quaternion(s) (x, y, z, w) -> rotation vector(s) theta * k in radians.

    theta = 2 atan2(|v|, w) in [0, pi] after making w >= 0, so q and -q give the
    same vector; for tiny angles a series replaces atan2(|v|, w) / |v|, so the
    relative accuracy holds down to the smallest angles.  At theta = pi the
    vector returned has its first non-zero component positive.  The exact norm
    of the three floats returned is at most math.pi (the float below pi): a
    half turn about a skew axis, whose rounding could put it an ulp or two
    past, is scaled down by those ulps.

    q: shape (4,) or (N, 4), any finite non-zero scale.  Returns (3,) or (N, 3).
    """
    u = _quaternion_input(q)
    if type(u) is tuple:
        return np.array(_q2v_1(*_canon4(*u)))
    return _rows(_q2v_N(_canon_batch(u)))


def matrix_to_quat(R):
    """Rotation matrix/matrices -> canonical unit quaternion(s) (x, y, z, w).

    R: 9 numbers row-major, 3x3, (N, 9) or (N, 3, 3); validated by
    check_rotation_matrix.  Shepperd's method: the component computed from a
    square root is the largest of w, x, y, z (chosen by the largest of the
    trace and the diagonal), the others from off-diagonal sums/differences, so
    it is well conditioned near 0 and near pi.  The result is normalised (a
    matrix orthonormal only within the tolerance gives a unit quaternion) and
    canonical: w >= 0, and at w == 0 the first non-zero of x, y, z positive.

    Returns shape (4,) or (N, 4).
    """
    v = _matrix_input(R)
    if type(v) is tuple:
        return np.array(_m2q_1(*v))
    return _rows(_m2q_N(v))


def matrix_to_zyx(R):
    """Rotation matrix/matrices -> Z-Y-X Euler angles (x, y, z), as quat_to_zyx.

    R as in matrix_to_quat.  Returns (3,) or (N, 3).
    """
    v = _matrix_input(R)
    if type(v) is tuple:
        return np.array(_q2zyx_1(*_m2q_1(*v)))
    return _rows(_q2zyx_N(_m2q_N(v)))


def zyx_to_quat(angles):
    """Z-Y-X Euler angles (x, y, z) in radians -> canonical unit quaternion(s).

    The quaternion of R = Rz(z) Ry(y) Rx(x), i.e. qz * qy * qx.  angles: shape
    (3,) or (N, 3), any finite values.  Returns (4,) or (N, 4), w >= 0.
    """
    v = _vector3_input(angles, "Z-Y-X angles")
    if type(v) is tuple:
        return np.array(_zyx2q_1(*v))
    return _rows(_zyx2q_N(v))


def zyx_to_matrix(angles):
    """Z-Y-X Euler angles (x, y, z) in radians -> R = Rz(z) Ry(y) Rx(x).

    angles: shape (3,) or (N, 3), any finite values.  Returns (3, 3) or (N, 3, 3).
    """
    v = _vector3_input(angles, "Z-Y-X angles")
    if type(v) is tuple:
        return np.array(_zyx2m_1(*v)).reshape(3, 3)
    return _matrices(_zyx2m_N(v))


def rotvec_to_quat(v):
    """Rotation vector(s) theta * k (radians) -> canonical unit quaternion(s).

    q = (sin(theta/2) k, cos(theta/2)), then made canonical (w >= 0; a
    vector with theta > pi gives the quaternion of the equivalent rotation by
    an angle in [0, pi]).  Tiny angles use the series of sin(theta/2)/theta.
    A vector past about 1.3e154, whose squares overflow, has its norm from
    the squares scaled by powers of two (no hypot: theta is the same float on
    every platform); past theta = 2^20 rad, sin and cos of theta/2 come from
    the C library (math, exact argument reduction) in the batch path too, so
    the answer of a huge vector does not depend on the numpy release.
    v: shape (3,) or (N, 3), any finite values.  Returns (4,) or (N, 4).
    """
    u = _vector3_input(v, "rotation vector")
    if type(u) is tuple:
        return np.array(_v2q_1(*u))
    return _rows(_v2q_N(u))


def rotvec_to_matrix(v):
    """Rotation vector(s) theta * k (radians) -> rotation matrix/matrices.

    v: shape (3,) or (N, 3), any finite values.  Returns (3, 3) or (N, 3, 3).
    """
    u = _vector3_input(v, "rotation vector")
    if type(u) is tuple:
        return np.array(_q2m_1(*_v2q_1(*u))).reshape(3, 3)
    return _matrices(_q2m_N(_v2q_N(u)))

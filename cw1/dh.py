"""Standard Denavit-Hartenberg (DH) forward kinematics, pure numpy.

Conventions (shared by every model in :mod:`cw1.models` and by :mod:`cw1.urdf_dh`)
--------------------------------------------------------------------------------
* Link ``i`` (1-based, ``i = 1..n``) maps DH frame ``i-1`` to DH frame ``i``::

      A_i = Rz(theta_i) . Tz(d_i) . Tx(a_i) . Rx(alpha_i)

* The joint variable of joint ``i`` is computed from the joint reading ``q_i`` (radians)::

      theta_i(q) = polarity_i * q_i + offset_i + theta_i

  ``theta_i`` is the constant theta column of the DH table, ``polarity_i`` (+1 or -1) and
  ``offset_i`` map the readings (for example the ``/joint_states`` positions) to the table.
* Frame chain::

      base frame --base--> DH frame 0 --A_1--> frame 1 ... --A_n--> frame n --tool--> tool frame

* Units: metres and radians.  A pose is a 4x4 homogeneous float64 matrix ``T`` that maps
  coordinates in the child frame to the parent frame, ``p_parent = T @ [p_child, 1]``; its
  columns 0..2 are the child frame's x, y, z axes expressed in the parent frame, column 3 is
  the child frame's origin.

Functions
---------
``link_transform``                 one DH link matrix (broadcasting)
``fkine(model, q)``                base -> frame i for i = 1..n, shape (n, 4, 4), one pass
``fkine_poses(model, q)``          the same frames as (x, y, z, qx, qy, qz, qw) tuples
``fkine_tool(model, q)``           base -> tool, shape (4, 4)
``fkine_batch(model, Q)``          base -> tool for N configurations, shape (N, 4, 4)
``fkine_batch_all(model, Q)``      base -> frame i for N configurations, shape (N, n, 4, 4)
``check_joint_positions``          the validator for one joint reading vector
``check_joint_batch``              the validator for an (N, n) array of joint readings
``model_to_dict`` / ``model_from_dict`` / ``load_model`` / ``save_model``   YAML I/O
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Tuple, Union

import numpy as np
import yaml

from cw1._text import plain
from cw1.rotations import _m2q_1

__all__ = [
    "DHModel",
    "RIGID_TOL",
    "link_transform",
    "joint_variables",
    "check_joint_positions",
    "check_joint_batch",
    "fkine",
    "fkine_poses",
    "fkine_tool",
    "fkine_batch",
    "fkine_batch_all",
    "model_to_dict",
    "model_from_dict",
    "load_model",
    "save_model",
]

#: Tolerance of the rigidity test of ``base`` and ``tool``: max |R^T R - I|, |det R - 1| and the
#: deviation of the bottom row from (0, 0, 0, 1).
RIGID_TOL = 1e-9

# Number of configurations processed together by the batch functions: the working set
# (about 0.6 MB for a 5-joint arm) stays in the L2 cache and the peak memory stays small.
_BATCH_CHUNK = 4096

_VECTOR_FIELDS = ("a", "alpha", "d", "theta", "polarity", "offset", "lower", "upper")
_REQUIRED_KEYS = ("name", "source", "joint_names", "a", "alpha", "d", "theta",
                  "polarity", "offset", "lower", "upper")
_OPTIONAL_KEYS = ("base", "tool")


# --------------------------------------------------------------------------------------------
# validation helpers (used by the DHModel constructor only)
# --------------------------------------------------------------------------------------------
def _float_array(key: str, value: Any) -> np.ndarray:
    """``value`` as a new float64 array; ValueError naming ``key`` if it is not numeric."""
    if isinstance(value, (str, bytes)):
        raise ValueError(f"'{key}': expected numbers, got the string {value!r}")
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"'{key}': expected numbers, got {plain(value)} ({exc})") from None
    return arr


def _vector(key: str, value: Any, n: int, allow_inf: bool = False) -> np.ndarray:
    """Validated read-only float vector of length ``n`` (finite unless ``allow_inf``)."""
    arr = _float_array(key, value)
    if arr.ndim != 1 or arr.shape[0] != n:
        raise ValueError(f"'{key}': expected {n} values (one per joint), got shape {arr.shape}")
    bad = np.isnan(arr) if allow_inf else ~np.isfinite(arr)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        rule = "NaN is not allowed" if allow_inf else "expected a finite number"
        raise ValueError(f"'{key}': entry {i} is {plain(arr[i])}; {rule}")
    arr.setflags(write=False)
    return arr


def _rigid(key: str, value: Any) -> np.ndarray:
    """Validated read-only 4x4 rigid transform (identity when ``value`` is None)."""
    if value is None:
        arr = np.eye(4)
    else:
        arr = _float_array(key, value)
        if arr.shape != (4, 4):
            raise ValueError(f"'{key}': expected a 4x4 homogeneous transform, got shape {arr.shape}")
        if not np.isfinite(arr).all():
            raise ValueError(f"'{key}': entries must be finite")
        bottom = np.abs(arr[3] - (0.0, 0.0, 0.0, 1.0)).max()
        if bottom > RIGID_TOL:
            raise ValueError(f"'{key}': bottom row must be (0, 0, 0, 1), got {arr[3].tolist()}")
        rot = arr[:3, :3]
        ortho = np.abs(rot.T @ rot - np.eye(3)).max()
        if ortho > RIGID_TOL:
            raise ValueError(f"'{key}': rotation part is not orthonormal "
                             f"(max |R^T R - I| = {ortho:.3g} > {RIGID_TOL:g})")
        det = np.linalg.det(rot)
        if abs(det - 1.0) > RIGID_TOL:
            raise ValueError(f"'{key}': rotation part has det {det:.6g}; a rigid transform has det +1 "
                             "(a reflection is not allowed)")
        arr[3] = (0.0, 0.0, 0.0, 1.0)
    arr.setflags(write=False)
    return arr


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    arr.setflags(write=False)
    return arr


class _Kinematics:
    """Constants derived once from a model, used by the FK functions.

    Single configuration (``fkine``, ``fkine_poses``, ``fkine_tool``): for five or so joints,
    plain float arithmetic beats numpy's per-call overhead, so ``links`` holds per joint the
    Python floats (polarity, offset + theta, a, cos alpha, sin alpha, d) and ``base12`` the top
    three rows of ``base``; :func:`_frame_rows` runs the chain on them.  (cos and sin are taken of
    theta itself, not sin(theta + pi/2): for large readings theta + pi/2 rounds, and the frames
    would stop being rigid.)

    Batch: A_i = Rz(th_i) . C_i with the constant C_i = Tz(d_i) Tx(a_i) Rx(alpha_i); the product by
    Rz acts on two columns only and the product by C_i is one matrix product per chunk.
    """

    __slots__ = ("n", "shape", "pol", "off", "links", "base12", "zeros", "tool_is_identity",
                 "CT", "CT_tool", "base_cols")

    def __init__(self, m: "DHModel"):
        n = len(m.joint_names)
        self.n = n
        self.shape = (n,)
        ca, sa = np.cos(m.alpha), np.sin(m.alpha)
        self.pol = _readonly(m.polarity)
        self.off = _readonly(m.offset + m.theta)
        self.links = tuple(zip(self.pol.tolist(), self.off.tolist(), m.a.tolist(), ca.tolist(),
                               sa.tolist(), m.d.tolist()))
        self.base12 = tuple(m.base[:3].ravel().tolist())
        self.zeros = _readonly(np.zeros(n))
        self.tool_is_identity = bool(np.array_equal(m.tool, np.eye(4)))
        # batch constants: C_i^T (the chunk state holds columns), and C_n . tool folded in
        C = np.zeros((n, 4, 4))
        C[:, 0, 0] = 1.0
        C[:, 0, 3] = m.a
        C[:, 1, 1] = ca
        C[:, 1, 2] = -sa
        C[:, 2, 1] = sa
        C[:, 2, 2] = ca
        C[:, 2, 3] = m.d
        C[:, 3, 3] = 1.0
        self.CT = _readonly(C.transpose(0, 2, 1))
        self.CT_tool = _readonly((C[-1] @ m.tool).T)
        # columns of the top 3 rows of base, shape (4, 3, 1) for broadcasting over a chunk
        self.base_cols = _readonly(m.base[:3].T[:, :, None])


# --------------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class DHModel:
    """A serial revolute arm described by a standard DH table (the model as data).

    Attributes (arrays are float64, shape (n,), read-only copies of what was passed in):
        name:        model name.
        joint_names: the n joint names in chain order (as in ``/joint_states``).
        a:           link lengths a_i [m] (distance along x_i from z_{i-1} to z_i; >= 0 by convention).
        alpha:       link twists alpha_i [rad] (angle from z_{i-1} to z_i about x_i).
        d:           link offsets d_i [m] (distance along z_{i-1} from x_{i-1} to x_i).
        theta:       constant theta column of the DH table [rad].
        polarity:    +1.0 or -1.0 per joint (default all +1).
        offset:      reading calibration [rad] (default all 0).
                     Joint variable: theta_i(q) = polarity_i * q_i + offset_i + theta_i.
        base:        4x4 rigid transform base frame -> DH frame 0 (default identity).
        tool:        4x4 rigid transform DH frame n -> tool frame (default identity).
        lower/upper: limits of the joint readings q [rad] (default -inf / +inf; +-inf allowed).
        source:      one line saying where the numbers come from.

    The constructor validates everything (lengths agree with ``joint_names``, values finite,
    polarity in {+1, -1}, lower <= upper, base/tool rigid within ``RIGID_TOL``) and raises
    ValueError naming the offending field.  Instances are immutable; compare them field by field.
    """

    name: str
    joint_names: Tuple[str, ...]
    a: np.ndarray
    alpha: np.ndarray
    d: np.ndarray
    theta: np.ndarray
    polarity: Optional[np.ndarray] = None
    offset: Optional[np.ndarray] = None
    base: Optional[np.ndarray] = None
    tool: Optional[np.ndarray] = None
    lower: Optional[np.ndarray] = None
    upper: Optional[np.ndarray] = None
    source: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"'name': expected a non-empty string, got {self.name!r}")
        if not isinstance(self.source, str):
            raise ValueError(f"'source': expected a string, got {self.source!r}")
        if isinstance(self.joint_names, (str, bytes)):
            raise ValueError("'joint_names': expected a sequence of names, got a single string")
        try:
            names = tuple(self.joint_names)
        except TypeError:
            raise ValueError(f"'joint_names': expected a sequence of names, got {self.joint_names!r}") from None
        if not names:
            raise ValueError("'joint_names': a model needs at least one joint")
        for nm in names:
            if not isinstance(nm, str) or not nm.strip():
                raise ValueError(f"'joint_names': every name must be a non-empty string, got {nm!r}")
        if len(set(names)) != len(names):
            dup = sorted({nm for nm in names if names.count(nm) > 1})
            raise ValueError(f"'joint_names': names must be unique, repeated: {dup}")
        n = len(names)
        values = {
            "joint_names": names,
            "a": _vector("a", self.a, n),
            "alpha": _vector("alpha", self.alpha, n),
            "d": _vector("d", self.d, n),
            "theta": _vector("theta", self.theta, n),
            "polarity": _vector("polarity", np.ones(n) if self.polarity is None else self.polarity, n),
            "offset": _vector("offset", np.zeros(n) if self.offset is None else self.offset, n),
            "lower": _vector("lower", np.full(n, -np.inf) if self.lower is None else self.lower, n,
                             allow_inf=True),
            "upper": _vector("upper", np.full(n, np.inf) if self.upper is None else self.upper, n,
                             allow_inf=True),
            "base": _rigid("base", self.base),
            "tool": _rigid("tool", self.tool),
        }
        pol = values["polarity"]
        bad = (pol != 1.0) & (pol != -1.0)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"'polarity': entry {i} is {plain(pol[i])}; each polarity must be +1 or -1")
        lo, up = values["lower"], values["upper"]
        if (lo > up).any():
            i = int(np.flatnonzero(lo > up)[0])
            raise ValueError(f"'lower'/'upper': joint {names[i]!r} has lower {plain(lo[i])} "
                             f"> upper {plain(up[i])}")
        for key, val in values.items():
            object.__setattr__(self, key, val)
        object.__setattr__(self, "_kin", _Kinematics(self))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)


# --------------------------------------------------------------------------------------------
# link transform and joint readings
# --------------------------------------------------------------------------------------------
def link_transform(a, alpha, d, theta) -> np.ndarray:
    """Standard DH link matrix A = Rz(theta) . Tz(d) . Tx(a) . Rx(alpha).

    Args broadcast against each other (metres, radians); the result has shape
    ``broadcast_shape + (4, 4)`` and maps frame i to frame i-1 coordinates.
    Raises ValueError for non-numeric or non-finite input.
    """
    try:
        a, alpha, d, theta = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64)
                                                   for x in (a, alpha, d, theta)))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"link_transform: arguments must be numeric and broadcastable ({exc})") from None
    for key, x in zip(("a", "alpha", "d", "theta"), (a, alpha, d, theta)):
        if not np.isfinite(x).all():
            raise ValueError(f"link_transform: '{key}' must be finite")
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    out = np.zeros(a.shape + (4, 4))
    out[..., 0, 0] = ct
    out[..., 0, 1] = -st * ca
    out[..., 0, 2] = st * sa
    out[..., 0, 3] = a * ct
    out[..., 1, 0] = st
    out[..., 1, 1] = ct * ca
    out[..., 1, 2] = -ct * sa
    out[..., 1, 3] = a * st
    out[..., 2, 1] = sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = d
    out[..., 3, 3] = 1.0
    return out


_F64 = np.dtype(np.float64)


def _to_float_array(q: Any, what: str) -> np.ndarray:
    """``q`` as a float64 array (no copy for a float64 array); ValueError if not real numbers."""
    if type(q) is np.ndarray and q.dtype is _F64:
        return q
    if isinstance(q, (str, bytes)) or np.iscomplexobj(q):
        raise ValueError(f"{what} must be real numbers, got {plain(q):.80}")
    try:
        return np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be real numbers, got {plain(q):.80}") from None


def check_joint_positions(model: DHModel, q: Any) -> np.ndarray:
    """Validate one vector of joint readings for ``model``.

    Args:
        q: n joint readings [rad] in the order of ``model.joint_names`` (sequence or array).
    Returns:
        float64 array of shape (n,) (``q`` itself when it already is one; never modified).
    Raises:
        ValueError: wrong length/shape, non-numeric, NaN or infinite entries.
    Joint limits are not enforced (readings may sit slightly past an end stop).
    """
    arr = _to_float_array(q, "joint positions")
    k = model._kin
    if arr.shape != k.shape:
        raise ValueError(f"joint positions: expected {k.n} values for model {model.name!r} "
                         f"({', '.join(model.joint_names)}), got shape {arr.shape}")
    # q . 0 is 0 for finite q and NaN as soon as one entry is NaN or +-inf (inf * 0 = NaN).
    if arr.dot(k.zeros) != 0.0:
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"joint positions must be finite: {model.joint_names[i]} = {plain(arr[i])}")
    return arr


def check_joint_batch(model: DHModel, Q: Any) -> np.ndarray:
    """Validate N vectors of joint readings: array-like of shape (N, n) -> float64 (N, n).

    Same rules as :func:`check_joint_positions`; ValueError names the first bad row and joint.
    """
    arr = _to_float_array(Q, "joint position batch")
    n = model._kin.n
    if arr.ndim != 2 or arr.shape[1] != n:
        raise ValueError(f"joint position batch: expected an (N, {n}) array for model "
                         f"{model.name!r}, got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        r, c = (int(x[0]) for x in np.nonzero(bad))
        raise ValueError(f"joint position batch must be finite: row {r}, "
                         f"{model.joint_names[c]} = {plain(arr[r, c])}")
    return arr


def joint_variables(model: DHModel, q: Any) -> np.ndarray:
    """DH joint variables theta_i(q) = polarity_i * q_i + offset_i + theta_i [rad], shape (n,)."""
    q = check_joint_positions(model, q)
    return model.polarity * q + model._kin.off


# --------------------------------------------------------------------------------------------
# forward kinematics
# --------------------------------------------------------------------------------------------
def _joint_values(model: DHModel, q: Any):
    """``q`` validated by :func:`check_joint_positions`, as n Python floats (a tuple or list).

    A tuple or list of n finite floats (what a JointState message holds) or a float64 array of
    shape (n,) is checked here without numpy calls; anything else goes through
    ``check_joint_positions``, which converts it or raises its ValueError.
    """
    k = model._kin
    if type(q) is np.ndarray and q.dtype is _F64 and q.shape == k.shape:
        q = q.tolist()
    if type(q) in (tuple, list) and len(q) == k.n:
        for v in q:
            if type(v) is not float or v - v != 0.0:    # v - v is NaN for NaN and +-inf
                break
        else:
            return q
    return check_joint_positions(model, q).tolist()


def _frame_rows(k: _Kinematics, q) -> list:
    """base -> frame i (i = 1..n) for n finite float readings: n 12-tuples (top three rows, row-major).

    T_i = T_{i-1} . Rz(th_i) . Tz(d_i) . Tx(a_i) . Rx(alpha_i), applied column by column on the
    columns X, Y, Z, P of T: Rz mixes X and Y, Tz and Tx move P along Z and the new X, Rx mixes
    Y and Z.
    """
    r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz = k.base12
    out = []
    append = out.append
    cos, sin = math.cos, math.sin
    for (pol, off, a, ca, sa, d), qi in zip(k.links, q):
        th = pol * qi + off
        c = cos(th)
        s = sin(th)
        x0 = c * r00 + s * r01
        x1 = c * r10 + s * r11
        x2 = c * r20 + s * r21
        y0 = c * r01 - s * r00
        y1 = c * r11 - s * r10
        y2 = c * r21 - s * r20
        px += d * r02 + a * x0
        py += d * r12 + a * x1
        pz += d * r22 + a * x2
        r01 = ca * y0 + sa * r02
        r11 = ca * y1 + sa * r12
        r21 = ca * y2 + sa * r22
        r02 = ca * r02 - sa * y0
        r12 = ca * r12 - sa * y1
        r22 = ca * r22 - sa * y2
        r00 = x0
        r10 = x1
        r20 = x2
        append((r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz))
    return out


_BOTTOM = (0.0, 0.0, 0.0, 1.0)


def fkine(model: DHModel, q: Any) -> np.ndarray:
    """Poses of all DH frames for one configuration.

    Args:
        model: the DH model.
        q:     n joint readings [rad], order of ``model.joint_names``.
    Returns:
        float64 array T of shape (n, 4, 4): ``T[i-1]`` = base -> DH frame i
        (= base . A_1 ... A_i, i = 1..n), i.e. frame i expressed in the base frame [m].
        ``tool`` is not included (see :func:`fkine_tool`).
    Raises:
        ValueError: invalid ``q`` (see :func:`check_joint_positions`).
    One pass along the chain in float arithmetic (see :func:`fkine_poses` for the same frames
    as positions and quaternions, :func:`fkine_batch_all` for many configurations).
    """
    k = model._kin
    flat = []
    extend = flat.extend
    for row in _frame_rows(k, _joint_values(model, q)):
        extend(row)
        extend(_BOTTOM)
    return np.fromiter(flat, np.float64, 16 * k.n).reshape(k.n, 4, 4)


def fkine_poses(model: DHModel, q: Any) -> list:
    """All DH frames for one configuration as positions and unit quaternions.

    Args:
        model: the DH model.
        q:     n joint readings [rad], order of ``model.joint_names``.
    Returns:
        list of n tuples ``(x, y, z, qx, qy, qz, qw)`` of Python floats: the origin of DH frame i
        in the base frame [m] and the rotation base -> frame i as a unit quaternion, canonical
        (qw >= 0; see :func:`cw1.rotations.matrix_to_quat`).  The same frames as
        :func:`fkine` (``tool`` not included), in the form tf and geometry_msgs use.
    Raises:
        ValueError: invalid ``q`` (see :func:`check_joint_positions`).
    """
    out = []
    append = out.append
    for r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz in _frame_rows(
            model._kin, _joint_values(model, q)):
        # rotation parts of products of rigid transforms: no orthonormality check needed
        append((px, py, pz) + _m2q_1(r00, r01, r02, r10, r11, r12, r20, r21, r22))
    return out


def fkine_tool(model: DHModel, q: Any) -> np.ndarray:
    """Tool pose for one configuration: base -> tool = fkine(model, q)[-1] . tool, shape (4, 4)."""
    k = model._kin
    last = np.fromiter(_frame_rows(k, _joint_values(model, q))[-1] + _BOTTOM, np.float64,
                       16).reshape(4, 4)
    if k.tool_is_identity:
        return last
    return last.dot(model.tool)


def _batch(model: DHModel, Q: Any, all_frames: bool) -> np.ndarray:
    Q = check_joint_batch(model, Q)
    k = model._kin
    n = k.n
    N = Q.shape[0]
    out = np.empty((N, n, 4, 4) if all_frames else (N, 4, 4))
    out[..., 3, :] = (0.0, 0.0, 0.0, 1.0)
    m = min(_BATCH_CHUNK, max(N, 1))
    # chunk state: V[j, r, :] = entry (r, j) of the current transform (top 3 rows), per configuration
    V = np.empty((4, 3, m))
    W = np.empty((4, 3, m))
    t1 = np.empty((3, m))
    t2 = np.empty((3, m))
    th = np.empty((n, m))
    c = np.empty((n, m))
    s = np.empty((n, m))
    pol = k.pol[:, None]
    off = k.off[:, None]
    for start in range(0, N, m):
        size = min(m, N - start)
        if size < m:                       # last, shorter chunk: contiguous buffers of that size
            V, W = np.empty((4, 3, size)), np.empty((4, 3, size))
            t1, t2 = np.empty((3, size)), np.empty((3, size))
            th, c, s = np.empty((n, size)), np.empty((n, size)), np.empty((n, size))
        np.multiply(Q[start:start + size].T, pol, out=th)
        th += off
        np.cos(th, out=c)
        np.sin(th, out=s)
        V[...] = k.base_cols
        for i in range(n):
            # T . Rz(th): column 0 <- c col0 + s col1, column 1 <- c col1 - s col0
            u, v, ci, si = V[0], V[1], c[i], s[i]
            np.multiply(v, si, out=t1)
            np.multiply(u, si, out=t2)
            u *= ci
            u += t1
            v *= ci
            v -= t2
            # (T . Rz) . C_i: new column j = sum_k column k * C_i[k, j]
            CT = k.CT_tool if (i == n - 1 and not all_frames) else k.CT[i]
            np.dot(CT, V.reshape(4, -1), out=W.reshape(4, -1))
            V, W = W, V
            if all_frames:
                out[start:start + size, i, :3, :] = V.transpose(2, 1, 0)
        if not all_frames:
            out[start:start + size, :3, :] = V.transpose(2, 1, 0)
    return out


def fkine_batch(model: DHModel, Q: Any) -> np.ndarray:
    """Tool poses for N configurations (vectorised over N).

    Args:
        Q: joint readings [rad], shape (N, n), columns in the order of ``model.joint_names``.
    Returns:
        float64 array (N, 4, 4): ``out[k]`` = base -> tool for ``Q[k]`` (equals ``fkine_tool``).
    Raises:
        ValueError: wrong shape, non-numeric or non-finite entries.
    """
    return _batch(model, Q, all_frames=False)


def fkine_batch_all(model: DHModel, Q: Any) -> np.ndarray:
    """All DH frames for N configurations: float64 (N, n, 4, 4), ``out[k] == fkine(model, Q[k])``.

    ``tool`` is not included.  Raises ValueError like :func:`fkine_batch`.
    """
    return _batch(model, Q, all_frames=True)


# --------------------------------------------------------------------------------------------
# YAML I/O
# --------------------------------------------------------------------------------------------
def model_to_dict(model: DHModel) -> dict:
    """Plain-Python description of ``model`` (str, float, list) in the YAML key order.

    Keys: name, source, joint_names, a, alpha, d, theta, polarity, offset, lower, upper,
    base (4x4 nested list), tool (4x4 nested list).  Units: metres, radians.
    """
    out: dict = {"name": model.name, "source": model.source, "joint_names": list(model.joint_names)}
    for key in _VECTOR_FIELDS:
        out[key] = [float(x) for x in getattr(model, key)]
    out["base"] = [[float(x) for x in row] for row in model.base]
    out["tool"] = [[float(x) for x in row] for row in model.tool]
    return out


def model_from_dict(data: Any) -> DHModel:
    """Build a DHModel from a mapping with the keys of :func:`model_to_dict`.

    All keys but ``base`` and ``tool`` are required; unknown keys are rejected (catches typos).
    Raises ValueError naming the missing, unknown or invalid key.
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"a DH model description must be a mapping, got {type(data).__name__}")
    keys = set(data)
    missing = [k for k in _REQUIRED_KEYS if k not in keys]
    if missing:
        raise ValueError(f"DH model description is missing key(s): {', '.join(repr(k) for k in missing)}")
    unknown = sorted(str(k) for k in keys - set(_REQUIRED_KEYS) - set(_OPTIONAL_KEYS))
    if unknown:
        raise ValueError(f"DH model description has unknown key(s): {', '.join(repr(k) for k in unknown)}")
    names = data["joint_names"]
    if not isinstance(names, (list, tuple)):
        raise ValueError(f"'joint_names': expected a list of names, got {plain(names)}")
    kwargs = {k: data[k] for k in _VECTOR_FIELDS}
    for k in _VECTOR_FIELDS:
        if not isinstance(kwargs[k], (list, tuple)):
            raise ValueError(f"'{k}': expected a list of {len(names)} numbers, got {plain(kwargs[k])}")
    return DHModel(name=data["name"], joint_names=tuple(names), source=data["source"],
                   base=data.get("base"), tool=data.get("tool"), **kwargs)


def load_model(path: Union[str, Path]) -> DHModel:
    """Read a DH model from a YAML file (format of :func:`save_model`).

    Raises FileNotFoundError for a missing file and ValueError (prefixed with the path) for
    YAML syntax errors or an invalid model description.
    """
    path = Path(path)
    with path.open("r", encoding="utf-8") as fh:
        try:
            data = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: not valid YAML ({exc})") from None
    try:
        return model_from_dict(data)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def save_model(model: DHModel, path: Union[str, Path]) -> None:
    """Write ``model`` to a YAML file; floats are written with full precision (exact round trip)."""
    path = Path(path)
    text = yaml.safe_dump(model_to_dict(model), sort_keys=False, default_flow_style=None, width=100)
    header = (f"# Standard DH model '{model.name}' (cw1.dh YAML format).\n"
              "# A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i); "
              "theta_i(q) = polarity_i * q_i + offset_i + theta_i; metres, radians.\n")
    path.write_text(header + text, encoding="utf-8")

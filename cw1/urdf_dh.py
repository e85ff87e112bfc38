"""Standard DH parameters, joint polarity and offsets from a URDF serial chain.

Pipeline
--------
1. :func:`load_urdf` parses a URDF (file, XML text, or a ``.xacro`` file expanded by the
   ``xacro`` executable) with ``urdf_parser_py``.
2. :func:`chain_from_urdf` extracts the serial path ``base -> tip`` as a :class:`UrdfChain`:
   one :class:`ChainJoint` per moving joint, fixed joints folded into the neighbouring
   origins (and the trailing ones into ``tip_transform``).
3. :func:`urdf_chain_fk` / :func:`urdf_chain_fk_batch` are the URDF's own forward kinematics
   (compose each joint's origin with the rotation about its axis), independent of DH.
4. :func:`derive_dh` places the DH frames on the chain at q = 0 following the conventions of
   the project's DH contract and reads the table off them; the result is a
   :class:`cw1.dh.DHModel` with ``theta_i(q) = polarity_i * q_i + offset_i + theta_i``.
5. :func:`verify` checks the model against the URDF FK on seeded random configurations,
   q = 0 and the limits, frame by frame, and names the first DH row that disagrees.

Frame conventions (base frame coordinates, all at q = 0)
--------------------------------------------------------
* Joint i's axis line: point ``p_i`` (the joint frame origin), direction ``u_i`` (URDF axis
  vector, normalised, in base coordinates). ``polarity_i`` = sign of the largest-magnitude
  component of the URDF axis vector (as written, in the joint frame; on a tie the first of
  x, y, z wins). ``z_{i-1} = polarity_i * u_i`` lies on joint i's axis.
* Frame 0: z0 on joint 1's axis, origin at the foot of the perpendicular from the base
  origin; x0 = base x made perpendicular to z0 (if base x is nearly along z0, i.e. its
  perpendicular part is shorter than 1e-3, x0 = (base y made perpendicular) x z0).
  ``base`` = that frame, exactly the identity when it is within ``tol`` of it.
* Frames 1..n-1 from the pair (axis i, axis i+1), decided with ``tol``:
  skew -> x_i along the common normal from axis i to axis i+1 (a_i > 0), origin on axis i+1;
  intersecting (distance < tol) -> x_i = unit(z_{i-1} x z_i), origin at the intersection
  (for a near miss: the closest point on axis i+1, a_i = the signed miss, |a_i| < tol, so the
  FK stays exact);
  parallel / antiparallel (|z_{i-1} x z_i| < tol) -> the common normal through O_{i-1}
  (d_i = 0); coincident (parallel and distance < tol) -> x_i = x_{i-1}, a_i = 0.
* Frame n: z_n = +-z_{n-1}, the sign closest to the tip link's z (+ on a tie); if the tip
  origin is on axis n (distance < tol) the origin is the foot of the perpendicular and x_n is
  the tip x made perpendicular to z_n (tip y made perpendicular, turned to x, if tip x is
  along z_n); otherwise x_n points from axis n to the tip origin, a_n = that distance, and
  the origin is the tip origin. ``tool`` = the residual fixed transform frame n -> tip
  (exactly the identity when within ``tol`` of it).
* The table is read off A_i = F_{i-1}^-1 F_i; ``theta`` (the constant column) is 0 and
  ``offset_i`` = theta_i at q = 0; angles are wrapped to (-pi, pi]; rounding noise below
  1e-15 is removed (see ``_denoise``).

Tolerances: ``tol`` (default 1e-9, metres for distances, the sine of the angle for
parallelism, matrix entries for the identity snaps) only selects a construction branch; the
error a near-degenerate decision costs is measured by :func:`verify` against ``bound``
(default 1e-9, metres and radians).

Only revolute and continuous joints are supported (continuous: limits -inf..inf); prismatic,
planar and floating joints raise ``ValueError``. Mimic tags are ignored (each joint keeps its
own reading, as on ``/joint_states``).
"""
from __future__ import annotations

import contextlib
import math
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from typing import Optional, Sequence, Tuple

import numpy as np

from cw1 import dh
from cw1._text import plain

DEFAULT_TOL = 1e-9
DEFAULT_BOUND = 1e-9
DEFAULT_SAMPLES = 1000
DEFAULT_SEED = 0

_REVOLUTE_TYPES = ("revolute", "continuous")
# Sampling range used for joints without finite limits (continuous joints).
_UNLIMITED_RANGE = (-math.pi, math.pi)
# Configurations per verification chunk (bounds the memory of large --samples).
_VERIFY_CHUNK = 20000


# --------------------------------------------------------------------------- data
@dataclass(frozen=True)
class ChainJoint:
    """One moving joint of a serial chain.

    ``origin``: 4x4 fixed transform from the previous moving joint's child link frame (the
    base link for the first joint) to this joint's frame, with the fixed joints in between
    folded in. ``axis``: unit rotation axis in this joint's frame (the URDF vector normalised).
    ``axis_urdf``: the vector as written (it decides the polarity). ``lower``/``upper``:
    limits of the reading q in radians (-inf/inf for continuous joints). ``folded``: names of
    the fixed joints folded into ``origin``.
    """

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    axis_urdf: np.ndarray
    lower: float
    upper: float
    folded: Tuple[str, ...] = ()


@dataclass(frozen=True)
class UrdfChain:
    """The serial path base -> tip of a URDF.

    ``tip_transform``: fixed transform from the last moving joint's child link to the tip link
    (identity if they are the same link); ``tip_folded``: the fixed joints it contains.
    """

    robot_name: str
    base: str
    tip: str
    joints: Tuple[ChainJoint, ...]
    tip_transform: np.ndarray
    tip_folded: Tuple[str, ...] = ()
    source: str = ""

    @property
    def n(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> Tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints], dtype=float)

    @property
    def folded_joints(self) -> Tuple[str, ...]:
        names = []
        for j in self.joints:
            names.extend(j.folded)
        names.extend(self.tip_folded)
        return tuple(names)


@dataclass(frozen=True)
class Derivation:
    """Everything :func:`derive` found out.

    ``frames``: (n+1, 4, 4) DH frames 0..n at q = 0 in base link coordinates (frame 0 = base).
    ``pairs``: for i = 1..n-1 the relation of axes i and i+1: 'skew', 'intersecting',
    'parallel', 'antiparallel' or 'coincident'. ``last``: 'on axis' or 'off axis' (tip origin
    relative to axis n).
    """

    model: dh.DHModel
    chain: UrdfChain
    frames: np.ndarray
    pairs: Tuple[str, ...]
    last: str
    tol: float


@dataclass(frozen=True)
class VerifyReport:
    """Result of :func:`verify`.

    ``frame_errors``: (n+1, 2) worst [position (m), rotation (rad)] error per checked frame:
    row k < n compares DH frame k's z line with joint k+1's axis line (direction
    polarity * axis), row n compares the tool pose with the tip link pose.
    ``worst_position`` / ``worst_rotation``: worst tool-pose errors (m, rad);
    ``worst_axis_position`` / ``worst_axis_rotation``: worst axis-line errors.
    ``first_bad``: index of the first row above ``bound`` (None if all pass; NaN counts as
    above); ``offender`` names what that row implicates; ``worst_q``: the reading where that
    row's error is largest (the worst tool position error's reading if all pass).
    """

    samples: int
    seed: int
    bound: float
    frame_errors: np.ndarray
    worst_position: float
    worst_rotation: float
    worst_axis_position: float
    worst_axis_rotation: float
    worst_q: np.ndarray
    first_bad: Optional[int]
    offender: Optional[str]
    labels: Tuple[str, ...] = field(default=())

    @property
    def ok(self) -> bool:
        return self.first_bad is None

    def summary(self) -> str:
        lines = [
            "verification: %d configurations (q = 0, lower and upper limits, %d random, seed %d), bound %.1e"
            % (self.samples, self.samples - 3, self.seed, self.bound),
            "  tool pose vs URDF tip: worst position error %.3e m, worst rotation error %.3e rad"
            % (self.worst_position, self.worst_rotation),
            "  DH z axes vs URDF joint axes: worst line distance %.3e m, worst angle %.3e rad"
            % (self.worst_axis_position, self.worst_axis_rotation),
        ]
        if self.ok:
            lines.append("  OK: DH FK equals the URDF FK within %.1e" % self.bound)
        else:
            k = self.first_bad
            lines.append(
                "  FAILED: first disagreement at %s (position %.3e m, rotation %.3e rad): %s"
                % (self.labels[k], self.frame_errors[k, 0], self.frame_errors[k, 1], self.offender)
            )
            lines.append("  worst there at q = [%s] rad" % ", ".join("%.6g" % v for v in self.worst_q))
        return "\n".join(lines)


# --------------------------------------------------------------------------- small math
def _rpy_matrix(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr = math.cos(r), math.sin(r)
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def _pose_matrix(origin) -> np.ndarray:
    """4x4 matrix of a urdf_parser_py Pose (None = identity)."""
    T = np.eye(4)
    if origin is None:
        return T
    xyz = origin.xyz if origin.xyz is not None else (0.0, 0.0, 0.0)
    rpy = origin.rpy if origin.rpy is not None else (0.0, 0.0, 0.0)
    T[:3, :3] = _rpy_matrix(rpy)
    T[:3, 3] = [float(v) for v in xyz]
    return T


def _axis_rotation(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(N,4,4) rotations by ``angles`` (N,) about the unit ``axis`` (Rodrigues)."""
    angles = np.asarray(angles, dtype=float)
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s = np.sin(angles)[:, None, None]
    c = np.cos(angles)[:, None, None]
    R = np.eye(3) + s * K + (1.0 - c) * (K @ K)
    T = np.zeros(angles.shape + (4, 4))
    T[:, :3, :3] = R
    T[:, 3, 3] = 1.0
    return T


def _rigid_inverse(T: np.ndarray) -> np.ndarray:
    R = T[..., :3, :3]
    Ti = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    Ti[..., :3, :3] = Rt
    Ti[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    Ti[..., 3, 3] = 1.0
    return Ti


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _perp(v: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Component of v perpendicular to the unit vector z."""
    return v - np.dot(v, z) * z


def _frame(x: np.ndarray, z: np.ndarray, o: np.ndarray) -> np.ndarray:
    """Right-handed orthonormal frame with z axis ``z`` (unit) and x axis ``x`` made
    perpendicular to it (Gram-Schmidt), origin ``o``."""
    x = _unit(_perp(x, z))
    T = np.eye(4)
    T[:3, 0] = x
    T[:3, 1] = np.cross(z, x)
    T[:3, 2] = z
    T[:3, 3] = o
    return T


def wrap_angle(x):
    """Wrap angle(s) in radians to (-pi, pi]."""
    w = math.pi - np.mod(math.pi - np.asarray(x, dtype=float), 2.0 * math.pi)
    return float(w) if np.ndim(w) == 0 else w


def _rotation_angle(R: np.ndarray) -> np.ndarray:
    """Angle (rad) of rotation matrices (...,3,3), accurate near 0 and pi."""
    v = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    s = 0.5 * np.linalg.norm(v, axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(s, c)


def axis_polarity(axis_urdf: Sequence[float]) -> float:
    """+1.0 if the largest-magnitude component of the URDF axis vector is positive, else -1.0
    (ties: the first of x, y, z within 1e-12 of the largest magnitude)."""
    v = np.asarray(axis_urdf, dtype=float)
    m = np.max(np.abs(v))
    k = int(np.flatnonzero(np.abs(v) >= m - 1e-12)[0])
    return 1.0 if v[k] > 0 else -1.0


# --------------------------------------------------------------------------- URDF input
def find_xacro() -> str:
    """Path of the ``xacro`` executable: next to ``sys.executable``, else on PATH."""
    here = os.path.join(os.path.dirname(sys.executable), "xacro")
    if os.path.isfile(here) and os.access(here, os.X_OK):
        return here
    found = shutil.which("xacro")
    if found is None:
        raise ValueError("cannot expand xacro: no 'xacro' executable next to %s or on PATH" % sys.executable)
    return found


def expand_xacro(path: str) -> str:
    """URDF XML text of a ``.xacro`` file, expanded by the ``xacro`` executable."""
    if not os.path.isfile(path):
        raise ValueError("xacro file not found: %s" % path)
    exe = find_xacro()
    proc = subprocess.run([exe, path], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        raise ValueError("xacro failed on %s (exit %d): %s" % (path, proc.returncode, proc.stderr.strip()))
    return proc.stdout


@contextlib.contextmanager
def _quiet_urdf_parser(messages: list):
    """urdf_parser_py reports unknown tags (gazebo, transmission, ...) through a module-level
    ``on_error`` hook that writes to stderr; collect them instead while parsing."""
    from urdf_parser_py.xml_reflection import core

    saved = core.on_error
    core.on_error = messages.append
    try:
        yield
    finally:
        core.on_error = saved


def load_urdf(urdf_or_path):
    """Parse a URDF: a urdf_parser_py ``Robot`` (returned as is), URDF XML text (starts with
    '<'), or a path to a ``.urdf`` file or a ``.xacro`` file (expanded with ``xacro``).
    Returns ``(robot, source)`` where ``source`` describes the input in one line."""
    from urdf_parser_py.urdf import URDF, Robot

    if isinstance(urdf_or_path, Robot):
        return urdf_or_path, "URDF robot '%s'" % urdf_or_path.name
    if not isinstance(urdf_or_path, (str, os.PathLike)):
        raise ValueError("expected a URDF path, URDF XML text or a urdf_parser_py Robot, got %r"
                         % type(urdf_or_path).__name__)
    text = os.fspath(urdf_or_path)
    if text.lstrip().startswith("<"):
        xml, source = text.encode("utf-8"), "URDF text"
    else:
        if text.endswith(".xacro"):
            xml = expand_xacro(text).encode("utf-8")
        else:
            if not os.path.isfile(text):
                raise ValueError("URDF file not found: %s" % text)
            with open(text, "rb") as f:
                xml = f.read()
        source = text
    messages: list = []
    try:
        with _quiet_urdf_parser(messages):
            robot = URDF.from_xml_string(xml)
    except Exception as exc:  # lxml / ElementTree / urdf_parser_py errors
        raise ValueError("cannot parse URDF %s: %s" % (source, exc)) from exc
    return robot, source


# --------------------------------------------------------------------------- chain
def chain_from_urdf(urdf_or_path, base: str, tip: str) -> UrdfChain:
    """The serial chain from link ``base`` down to link ``tip``.

    Fixed joints are folded into the next moving joint's ``origin`` (or into
    ``tip_transform`` after the last one). Raises ValueError for an unknown link, a tip that is
    not below the base, a link with several parent joints (not a tree), a chain without moving
    joints, or an unsupported joint type (prismatic, planar, floating)."""
    robot, source = load_urdf(urdf_or_path)
    links = [l.name for l in robot.links]
    for role, name in (("base", base), ("tip", tip)):
        if name not in links:
            raise ValueError("unknown %s link '%s' (links: %s)" % (role, name, ", ".join(links)))
    if base == tip:
        raise ValueError("base and tip are the same link '%s'" % base)
    parent_joint = {}
    for j in robot.joints:
        if j.child in parent_joint:
            raise ValueError("link '%s' is the child of several joints ('%s', '%s'): not a tree, no serial path"
                             % (j.child, parent_joint[j.child].name, j.name))
        parent_joint[j.child] = j
    # walk up from the tip
    path = []
    link = tip
    seen = {tip}
    while link != base:
        j = parent_joint.get(link)
        if j is None:
            raise ValueError("tip link '%s' is not below base link '%s' (reached the root '%s')" % (tip, base, link))
        path.append(j)
        link = j.parent
        if link in seen:
            raise ValueError("kinematic loop through link '%s'" % link)
        seen.add(link)
    path.reverse()

    joints = []
    pending = np.eye(4)
    folded: list = []
    for j in path:
        T = _pose_matrix(j.origin)
        if j.type == "fixed":
            pending = pending @ T
            folded.append(j.name)
            continue
        if j.type not in _REVOLUTE_TYPES:
            if j.type == "prismatic":
                raise ValueError("joint '%s' is prismatic: not supported (the DH model has revolute joints only)"
                                 % j.name)
            raise ValueError("joint '%s' has unsupported type '%s' (supported: revolute, continuous, fixed)"
                             % (j.name, j.type))
        axis_urdf = np.array(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        norm = np.linalg.norm(axis_urdf)
        if not np.all(np.isfinite(axis_urdf)) or norm < 1e-12:
            raise ValueError("joint '%s' has an invalid axis %s" % (j.name, axis_urdf.tolist()))
        if j.type == "continuous" or j.limit is None:
            lo, hi = -math.inf, math.inf
        else:
            lo = float(j.limit.lower) if j.limit.lower is not None else -math.inf
            hi = float(j.limit.upper) if j.limit.upper is not None else math.inf
            if lo > hi:
                raise ValueError("joint '%s' has lower limit %g > upper limit %g" % (j.name, lo, hi))
        joints.append(ChainJoint(
            name=j.name, type=j.type, parent=j.parent, child=j.child,
            origin=pending @ T, axis=axis_urdf / norm, axis_urdf=axis_urdf,
            lower=lo, upper=hi, folded=tuple(folded)))
        pending = np.eye(4)
        folded = []
    if not joints:
        raise ValueError("no revolute or continuous joint between '%s' and '%s'" % (base, tip))
    return UrdfChain(robot_name=robot.name or "robot", base=base, tip=tip, joints=tuple(joints),
                     tip_transform=pending, tip_folded=tuple(folded), source=source)


def check_chain_positions(chain: UrdfChain, Q) -> np.ndarray:
    """The one validator of joint readings for a chain: (n,) or (N, n), finite -> float array (N, n)."""
    Q = np.asarray(Q, dtype=float)
    if Q.ndim == 1:
        Q = Q[None, :]
    if Q.ndim != 2 or Q.shape[1] != chain.n:
        raise ValueError("joint readings must have shape (%d,) or (N, %d), got %s" % (chain.n, chain.n, Q.shape))
    if not np.all(np.isfinite(Q)):
        raise ValueError("joint readings must be finite")
    return Q


def _chain_poses(chain: UrdfChain, Q: np.ndarray):
    """Batched URDF FK. Returns (joint frames (N,n,4,4), link frames (N,n,4,4), tip (N,4,4)),
    all in base link coordinates. Joint frame i = where joint i's axis is (before its rotation)."""
    N = Q.shape[0]
    T = np.broadcast_to(np.eye(4), (N, 4, 4)).copy()
    J = np.empty((N, chain.n, 4, 4))
    L = np.empty((N, chain.n, 4, 4))
    for i, jt in enumerate(chain.joints):
        T = T @ jt.origin
        J[:, i] = T
        T = T @ _axis_rotation(jt.axis, Q[:, i])
        L[:, i] = T
    return J, L, T @ chain.tip_transform


def urdf_chain_fk(chain: UrdfChain, q) -> np.ndarray:
    """URDF forward kinematics for one reading vector q (n,) in radians.

    Returns (n+1, 4, 4): the poses (base link coordinates) of each moving joint's child link,
    then the tip link's pose."""
    return urdf_chain_fk_batch(chain, check_chain_positions(chain, np.ravel(q)))[0]


def urdf_chain_fk_batch(chain: UrdfChain, Q) -> np.ndarray:
    """Vectorised :func:`urdf_chain_fk` for Q (N, n): returns (N, n+1, 4, 4)."""
    Q = check_chain_positions(chain, Q)
    _, L, tip = _chain_poses(chain, Q)
    return np.concatenate([L, tip[:, None]], axis=1)


# --------------------------------------------------------------------------- derivation
def _close_to_identity(T: np.ndarray, tol: float) -> bool:
    return bool(np.max(np.abs(T - np.eye(4))) <= tol)


def _dh_row(F_prev: np.ndarray, F: np.ndarray):
    """(a, alpha, d, theta) of A = F_prev^-1 F, read as Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    A = _rigid_inverse(F_prev) @ F
    theta = math.atan2(A[1, 0], A[0, 0])
    alpha = math.atan2(A[2, 1], A[2, 2])
    d = A[2, 3]
    a = A[0, 3] * math.cos(theta) + A[1, 3] * math.sin(theta)
    return a, alpha, d, theta


_DENOISE = 1e-15


def _denoise(x: np.ndarray, angles: bool = False) -> np.ndarray:
    """Remove rounding noise from derived numbers: a value within 1e-15 (times max(1, |x|)) of
    zero, of a number with 12 decimals or, for angles, of a multiple of pi/2 becomes that
    number. The change is below 1e-15, far under any tolerance; it keeps a >= 0 exact and the
    table and YAML readable (0.135 rather than 0.13499999999999998)."""
    out = np.array(x, dtype=float)
    flat = out.reshape(-1)
    for k, v in enumerate(flat):
        eps = _DENOISE * max(1.0, abs(v))
        candidates = [0.0, round(v, 12)]
        if angles:
            candidates.append(round(v / (math.pi / 2)) * (math.pi / 2))
        for c in candidates:
            if abs(v - c) <= eps:
                flat[k] = c
                break
    return out


def derive(urdf_or_path, base: str, tip: str, tol: float = DEFAULT_TOL, name: Optional[str] = None) -> Derivation:
    """Derive the standard DH model of the chain base -> tip (see the module docstring for the
    frame conventions). ``urdf_or_path``: see :func:`load_urdf`, or a :class:`UrdfChain` (then
    ``base`` and ``tip`` are taken from it). Raises ValueError like :func:`chain_from_urdf`."""
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise ValueError("tol must be a positive finite number, got %s" % plain(tol))
    chain = urdf_or_path if isinstance(urdf_or_path, UrdfChain) else chain_from_urdf(urdf_or_path, base, tip)
    base, tip = chain.base, chain.tip
    n = chain.n
    J, _, tipT = _chain_poses(chain, np.zeros((1, n)))
    J, tipT = J[0], tipT[0]
    pol = np.array([axis_polarity(j.axis_urdf) for j in chain.joints])
    p = J[:, :3, 3]                                                     # points on the axes
    w = np.array([pol[i] * (J[i, :3, :3] @ jt.axis) for i, jt in enumerate(chain.joints)])
    w = w / np.linalg.norm(w, axis=1)[:, None]                          # z_{i-1} directions

    frames = np.empty((n + 1, 4, 4))
    # frame 0
    z0 = w[0]
    o0 = p[0] - np.dot(p[0], z0) * z0
    ex, ey = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    if np.linalg.norm(_perp(ex, z0)) > 1e-3:
        x0 = ex
    else:
        x0 = np.cross(_unit(_perp(ey, z0)), z0)
    F0 = _frame(x0, z0, o0)
    if _close_to_identity(F0, tol):
        F0 = np.eye(4)
    frames[0] = F0

    pairs = []
    for i in range(1, n):                    # frame i: axes i (w[i-1], p[i-1]) and i+1 (w[i], p[i])
        zp, zi = frames[i - 1][:3, 2], w[i]
        Op, xp = frames[i - 1][:3, 3], frames[i - 1][:3, 0]
        c = np.cross(zp, zi)
        s = np.linalg.norm(c)
        if s >= tol:
            nrm = c / s
            r = p[i] - Op
            delta = float(np.dot(r, nrm))
            # foot on axis i+1 of the common normal: solve Op + t zp + delta nrm = p[i] + u zi
            M = np.column_stack([zp, -zi])
            t, u = np.linalg.lstsq(M, p[i] - Op - delta * nrm, rcond=None)[0]
            Oi = p[i] + u * zi
            if abs(delta) >= tol:
                xi = np.sign(delta) * nrm
                pairs.append("skew")
            else:
                xi = nrm
                pairs.append("intersecting")
        else:
            Oi = p[i] + np.dot(Op - p[i], zi) * zi          # foot of the perpendicular from O_{i-1}
            r = Oi - Op
            dist = np.linalg.norm(r)
            kind = "parallel" if np.dot(zp, zi) > 0 else "antiparallel"
            if dist >= tol:
                xi = r / dist
                pairs.append(kind)
            else:
                xi = xp
                pairs.append("coincident")
        frames[i] = _frame(xi, zi, Oi)

    # frame n
    zp, Op = frames[n - 1][:3, 2], frames[n - 1][:3, 3]
    tip_o, tip_R = tipT[:3, 3], tipT[:3, :3]
    zn = zp if np.dot(zp, tip_R[:, 2]) >= 0 else -zp
    foot = Op + np.dot(tip_o - Op, zp) * zp
    r = tip_o - foot
    dist = np.linalg.norm(r)
    if dist >= tol:
        Fn = _frame(r / dist, zn, tip_o)
        last = "off axis"
    else:
        tx, ty = tip_R[:, 0], tip_R[:, 1]
        if np.linalg.norm(_perp(tx, zn)) > 1e-3:
            xn = tx
        else:
            xn = np.cross(_unit(_perp(ty, zn)), zn)
        Fn = _frame(xn, zn, foot)
        last = "on axis"
    frames[n] = Fn
    tool = _rigid_inverse(Fn) @ tipT
    if _close_to_identity(tool, tol):
        tool = np.eye(4)
    base_T = frames[0].copy()
    base_T[:3] = _denoise(base_T[:3])
    tool[:3] = _denoise(tool[:3])

    rows = np.array([_dh_row(frames[i - 1], frames[i]) for i in range(1, n + 1)])
    a, alpha, d, theta0 = rows.T
    model = dh.DHModel(
        name=name or "%s_%s_to_%s" % (chain.robot_name, base, tip),
        joint_names=chain.joint_names,
        a=_denoise(a), alpha=_denoise(wrap_angle(alpha), angles=True), d=_denoise(d), theta=np.zeros(n),
        polarity=pol, offset=_denoise(wrap_angle(theta0), angles=True),
        base=base_T, tool=tool,
        lower=chain.lower, upper=chain.upper,
        source="derived by cw1.urdf_dh from %s (%s -> %s)" % (chain.source, base, tip),
    )
    return Derivation(model=model, chain=chain, frames=frames, pairs=tuple(pairs), last=last, tol=tol)


def derive_dh(urdf_or_path, base: str, tip: str, tol: float = DEFAULT_TOL, name: Optional[str] = None) -> dh.DHModel:
    """The standard DH model (cw1.dh.DHModel) of the chain base -> tip; see :func:`derive`."""
    return derive(urdf_or_path, base, tip, tol=tol, name=name).model


# --------------------------------------------------------------------------- verification
def sample_configurations(chain: UrdfChain, samples: int = DEFAULT_SAMPLES, seed: int = DEFAULT_SEED) -> np.ndarray:
    """(samples + 3, n) readings: q = 0, the lower limits, the upper limits, then ``samples``
    seeded uniform draws within the limits (joints without finite limits: [-pi, pi])."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 0:
        raise ValueError("samples must be a non-negative integer, got %s" % plain(samples))
    lo, hi = chain.lower.copy(), chain.upper.copy()
    lo[~np.isfinite(lo)] = _UNLIMITED_RANGE[0]
    hi[~np.isfinite(hi)] = _UNLIMITED_RANGE[1]
    rng = np.random.default_rng(seed)
    Q = rng.uniform(lo, hi, size=(int(samples), chain.n))
    return np.vstack([np.zeros(chain.n), lo, hi, Q])


def _line_distance(o: np.ndarray, z: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Symmetric distance (N,) of two nearly equal lines (o, z) and (p, u): the larger of
    dist(p, line o) and dist(o, line p)."""
    r = p - o
    d1 = np.linalg.norm(r - np.sum(r * z, -1)[:, None] * z, axis=-1)
    d2 = np.linalg.norm(r - np.sum(r * u, -1)[:, None] * u, axis=-1)
    return np.maximum(d1, d2)


def verify(model: dh.DHModel, chain: UrdfChain, samples: int = DEFAULT_SAMPLES, seed: int = DEFAULT_SEED,
           bound: float = DEFAULT_BOUND) -> VerifyReport:
    """Compare the DH model with the URDF chain's own FK.

    Configurations: :func:`sample_configurations`. Checks, in chain order: for k = 0..n-1 the
    z line of DH frame k (``cw1.dh.fkine``; frame 0 = ``base``) against joint k+1's axis line
    (direction polarity * axis) - these hold for any valid DH frame choice; then the tool pose
    (``fkine(...)[-1] @ tool``) against the tip link pose. ``first_bad`` is the first check
    whose worst error exceeds ``bound``: check 0 implicates the base transform, check k the DH
    row of joint k (frame k = frame k-1 . A_k), check n joint n's row or the tool transform."""
    if not (isinstance(bound, (int, float)) and bound > 0):
        raise ValueError("bound must be a positive number, got %s" % plain(bound))
    if tuple(model.joint_names) != chain.joint_names:
        raise ValueError("model joints %s do not match the chain joints %s"
                         % (list(model.joint_names), list(chain.joint_names)))
    n = chain.n
    Q = sample_configurations(chain, samples, seed)
    N = Q.shape[0]
    frame_errors = np.zeros((n + 1, 2))
    arg_worst = np.zeros((n + 1, 2), dtype=int)
    for start in range(0, N, _VERIFY_CHUNK):
        errs = _frame_errors(model, chain, Q[start:start + _VERIFY_CHUNK])     # (n+1, m, 2)
        errs = np.where(np.isnan(errs), np.inf, errs)                          # NaN counts as bad
        idx = np.argmax(errs, axis=1)                                          # (n+1, 2)
        val = np.take_along_axis(errs, idx[:, None, :], axis=1)[:, 0, :]
        better = val > frame_errors
        frame_errors = np.where(better, val, frame_errors)
        arg_worst = np.where(better, idx + start, arg_worst)
    labels = tuple(["DH frame %d z axis vs axis of %s" % (k, chain.joints[k].name) for k in range(n)]
                   + ["tool pose vs tip link '%s'" % chain.tip])
    bad = np.flatnonzero(np.any(frame_errors > bound, axis=1))
    first_bad = int(bad[0]) if bad.size else None
    offender = None
    if first_bad is None:
        worst_q = Q[arg_worst[n, 0]]
    else:
        worst_q = Q[arg_worst[first_bad, int(np.argmax(frame_errors[first_bad] > bound))]]
        if first_bad == 0:
            offender = "the base transform (frame 0 is not on the axis of %s)" % chain.joints[0].name
        elif first_bad < n:
            offender = "DH row %d (joint %s)" % (first_bad, chain.joints[first_bad - 1].name)
        else:
            offender = "DH row %d (joint %s) or the tool transform" % (n, chain.joints[n - 1].name)
    return VerifyReport(
        samples=N, seed=seed, bound=bound, frame_errors=frame_errors,
        worst_position=float(frame_errors[n, 0]), worst_rotation=float(frame_errors[n, 1]),
        worst_axis_position=float(frame_errors[:n, 0].max()), worst_axis_rotation=float(frame_errors[:n, 1].max()),
        worst_q=worst_q.copy(), first_bad=first_bad, offender=offender, labels=labels)


def _frame_errors(model: dh.DHModel, chain: UrdfChain, Q: np.ndarray) -> np.ndarray:
    """(n+1, N, 2) [position (m), angle (rad)] errors of the checks of :func:`verify` for Q (N, n)."""
    n = chain.n
    N = Q.shape[0]
    J, _, tip = _chain_poses(chain, Q)
    F = dh.fkine_batch_all(model, Q)                                 # (N, n, 4, 4)
    base = np.broadcast_to(np.asarray(model.base, dtype=float), (N, 4, 4))
    dh_frames = np.concatenate([base[:, None], F], axis=1)           # frames 0..n
    pol = np.asarray(model.polarity, dtype=float)
    errs = np.empty((n + 1, N, 2))
    for k in range(n):
        z = dh_frames[:, k, :3, 2]
        o = dh_frames[:, k, :3, 3]
        u = pol[k] * np.einsum("nij,j->ni", J[:, k, :3, :3], chain.joints[k].axis)
        pt = J[:, k, :3, 3]
        errs[k, :, 0] = _line_distance(o, z, pt, u)
        errs[k, :, 1] = np.arctan2(np.linalg.norm(np.cross(z, u), axis=-1), np.sum(z * u, -1))
    T = dh_frames[:, n] @ np.asarray(model.tool, dtype=float)
    errs[n, :, 0] = np.linalg.norm(T[:, :3, 3] - tip[:, :3, 3], axis=-1)
    errs[n, :, 1] = _rotation_angle(np.swapaxes(T[:, :3, :3], -1, -2) @ tip[:, :3, :3])
    return errs


# --------------------------------------------------------------------------- printing
def _fmt(v: float, width: int = 12) -> str:
    if abs(v) < 1e-12:
        v = 0.0
    return ("%.9g" % v).rjust(width)


def _fmt_matrix(T: np.ndarray, indent: str = "  ") -> str:
    return "\n".join(indent + "[" + " ".join(_fmt(x, 13) for x in row) + " ]" for row in T)


def format_derivation(der: Derivation) -> str:
    """Human-readable DH table, polarity/offsets, base and tool transforms of a derivation."""
    m, ch = der.model, der.chain
    n = ch.n
    width = max(5, max(len(s) for s in ch.joint_names))
    lines = [
        "URDF: %s  robot '%s'  chain %s -> %s: %d revolute joints" % (ch.source, ch.robot_name, ch.base, ch.tip, n),
        "fixed joints folded: %s" % (", ".join(ch.folded_joints) or "none"),
        "standard DH: A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i),  theta_i = polarity_i*q_i + offset_i + theta_i",
        "",
        "%s %s %s %s %s %s %s %s %s  %s" % (
            " i", "joint".ljust(width), "a [m]".rjust(12), "alpha [rad]".rjust(12), "d [m]".rjust(12),
            "theta [rad]".rjust(12), "polarity".rjust(8), "offset [rad]".rjust(12), "offset [deg]".rjust(12),
            "axis i vs i+1"),
    ]
    kinds = list(der.pairs) + ["tip " + der.last]
    for i in range(n):
        lines.append("%2d %s %s %s %s %s %8s %s %s  %s" % (
            i + 1, ch.joint_names[i].ljust(width), _fmt(m.a[i]), _fmt(m.alpha[i]), _fmt(m.d[i]),
            _fmt(m.theta[i]), "%+d" % int(m.polarity[i]), _fmt(m.offset[i]), _fmt(math.degrees(m.offset[i])),
            kinds[i]))
    lines.append("")
    lines.append("alpha [deg]: " + " ".join(_fmt(math.degrees(x), 0) for x in m.alpha))
    lines.append("joint limits (readings q) [rad]: " + ", ".join(
        "%s [%s, %s]" % (nm, _fmt(lo, 0), _fmt(hi, 0)) for nm, lo, hi in zip(ch.joint_names, m.lower, m.upper)))
    for label, T in (("base (base link -> DH frame 0)", m.base), ("tool (DH frame %d -> tip link)" % n, m.tool)):
        if np.array_equal(np.asarray(T), np.eye(4)):
            lines.append("%s: identity" % label)
        else:
            lines.append("%s: not identity\n%s" % (label, _fmt_matrix(np.asarray(T))))
    return "\n".join(lines)

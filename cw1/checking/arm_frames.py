"""The frames of a Q5 part for the --json result: the student's beside the reference's (no ROS).

What a node's frames look like is shown to the student as a picture (:mod:`.arm_picture`); the
picture is drawn from the frames the node really sent, not from the table read off them, so a
frame that is no DH link is drawn where it is.  ``"frames"`` of a Q5 part in the --json result
(docs/checking.md, "Machine-readable result") holds them at two readings:

* ``home``: all joints 0 (where the frames of the coursework figure stack on the z axis), the
  frames of the checker's home probes;
* ``worst``: the kinematics reading where the student's frames are farthest from the
  reference's: the largest distance between two origins of one frame (the student's lengths
  times ``unit``), or, when every origin is within POS_TOL (5e-4 m) at every reading, the
  largest angle between two rotations of one frame.

and the reference's frames at the same readings: the table level (a) was compared with (the
nearest table it accepts, with the student's own values where it leaves them free; standard or
modified DH as its rows' form says, :func:`reference_frames`) when level (a) failed, otherwise
(the picture is then about level (b)) the package's model level (b) compares with
(:data:`cw1.models.YOUBOT_5B`, the reference arm's derived 5d table).

A frame is a pose ``[x, y, z, qx, qy, qz, qw]`` of base_link -> frame i (metres; a unit
quaternion, the rotation nearest the frame's rotation part), a number that is not finite is
null.  :func:`frames_json` makes the dict, :func:`read_frames` reads it back tolerantly (as
:func:`cw1.checking.feedback.read_table` reads ``"table"``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

import numpy as np

from cw1 import dh
from cw1.models import JOINT_NAMES, YOUBOT_5B, YOUBOT_5D
from cw1.rotations import _m2q_1, quat_to_matrix
from .identify import _project_rotation, _rotation_angles
from .tolerances import ANG_TOL, POS_TOL

__all__ = ["FRAME_COUNT", "Reading", "ArmFrames", "pose", "pose_matrix", "reference_frames", "length_unit",
           "frames_json", "read_frames"]

#: The frames of a part (A1 .. A5).
FRAME_COUNT = 5
_LINK_KEYS = ("a", "alpha", "d", "theta")


# --------------------------------------------------------------------------------------------
# poses
# --------------------------------------------------------------------------------------------
def _num(v) -> Optional[float]:
    v = float(v)
    return v if math.isfinite(v) else None


def pose(T) -> List[Optional[float]]:
    """[x, y, z, qx, qy, qz, qw] of a 4x4 pose: its origin [m] and the unit quaternion of the
    rotation nearest its rotation part; a value that is not finite is None (a NaN rotation gives
    four None)."""
    T = np.asarray(T, dtype=float)
    out = [_num(v) for v in T[:3, 3]]
    R = T[:3, :3]
    if not np.isfinite(R).all():
        return out + [None] * 4
    x, y, z, w = _m2q_1(*_project_rotation(R).ravel().tolist())
    return out + [float(x), float(y), float(z), float(w)]


def pose_matrix(p) -> np.ndarray:
    """The 4x4 pose of ``[x, y, z, qx, qy, qz, qw]`` (None, a missing or a non-finite value: NaN
    in the origin or the whole rotation; a quaternion of any non-zero length is normalised)."""
    T = np.eye(4)
    vals = []
    for k in range(7):
        v = p[k] if isinstance(p, (list, tuple)) and k < len(p) else None
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))
        vals.append(float(v) if ok else math.nan)
    T[:3, 3] = vals[:3]
    try:
        T[:3, :3] = quat_to_matrix(vals[3:])
    except ValueError:          # a quaternion not finite, or zero
        T[:3, :3] = math.nan
    return T


# --------------------------------------------------------------------------------------------
# the reference
# --------------------------------------------------------------------------------------------
def _row_value(row, key):
    return row.get(key) if isinstance(row, dict) else getattr(row, key, None)


def reference_frames(rows: Sequence, q) -> Optional[np.ndarray]:
    """The (5, 4, 4) frames base_link -> frame i of a reference table at reading q [rad].

    rows: five rows, dicts as ``"reference"`` of the table's JSON (or
    :class:`cw1.checking.diagnose.RefRow`): ``sign``, ``a``, ``d`` [m], ``alpha``, ``theta``
    (the offset) [rad] and ``form``; theta_i = theta + sign * q_i; the link Rz(theta) Tz(d)
    Tx(a) Rx(alpha) (standard), Rx(alpha) Tx(a) Rz(theta) Tz(d) (form "modified").  None when a
    row or one of its numbers is missing.
    """
    rows = list(rows)
    q = np.asarray(q, dtype=float).ravel()
    if len(rows) != FRAME_COUNT or q.shape != (FRAME_COUNT,):
        return None
    out = np.empty((FRAME_COUNT, 4, 4))
    T = np.eye(4)
    for i, row in enumerate(rows):
        vals = [_row_value(row, k) for k in _LINK_KEYS]
        sign = _row_value(row, "sign")
        if any(not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) for v in vals) or \
                sign not in (1, -1, 1.0, -1.0):
            return None
        a, alpha, d, theta = (float(v) for v in vals)
        angle = theta + float(sign) * float(q[i])
        if _row_value(row, "form") == "modified":
            link = dh.link_transform(a, alpha, 0.0, 0.0) @ dh.link_transform(0.0, 0.0, d, angle)
        else:
            link = dh.link_transform(a, alpha, d, angle)
        T = T @ link
        out[i] = T
    return out


def length_unit(table) -> float:
    """The unit of the student's lengths: 0.001 when the table (its JSON, or a
    :class:`cw1.checking.identify.Table`) was read in millimetres, else 1."""
    if table is None:
        return 1.0
    unit = getattr(table, "unit", None)
    if isinstance(unit, (int, float)):
        return float(unit)
    rows = table.get("student") if isinstance(table, dict) else None
    if isinstance(rows, list) and any(isinstance(r, dict) and r.get("form") == "millimetres" for r in rows):
        return 0.001
    return 1.0


def _model(kind, arm):
    if kind == "5b":
        return YOUBOT_5B
    return arm.model if arm is not None else YOUBOT_5D


# --------------------------------------------------------------------------------------------
# the readings
# --------------------------------------------------------------------------------------------
def _errors(F, G, unit) -> np.ndarray:
    """(5, 2): per frame, the distance [m] between the origins (F's times unit) and the angle
    [rad] between the rotations (nan where not finite)."""
    out = np.full((FRAME_COUNT, 2), np.nan)
    pos = np.linalg.norm(F[:, :3, 3] * unit - G[:, :3, 3], axis=1)
    out[:, 0] = np.where(np.isfinite(pos), pos, np.nan)
    for i in range(FRAME_COUNT):
        if np.isfinite(F[i, :3, :3]).all() and np.isfinite(G[i, :3, :3]).all():
            out[i, 1] = float(_rotation_angles(G[i, :3, :3].T @ F[i, :3, :3]))
    return out


def _largest(values) -> Optional[float]:
    v = [float(x) for x in values if math.isfinite(x)]
    return max(v) if v else None


def _reading_json(label, q, F, G, unit) -> Dict:
    err = _errors(F, G, unit)
    return {"label": str(label), "q": [float(v) for v in q],
            "student": [pose(T) for T in F], "reference": [pose(T) for T in G],
            "error": {"position": _largest(err[:, 0]), "angle": _largest(err[:, 1])}}


def _home_frames(home) -> Optional[np.ndarray]:
    if home is None:
        return None
    H = np.asarray(home, dtype=float)
    if H.shape == (FRAME_COUNT, 4, 4):
        return H.copy()
    if H.shape == (FRAME_COUNT, 3):             # origins only: rotations unknown
        out = np.tile(np.eye(4), (FRAME_COUNT, 1, 1))
        out[:, :3, :3] = np.nan
        out[:, :3, 3] = H
        return out
    raise ValueError("home: expected the (5, 4, 4) frames (or (5, 3) origins) at the home reading, got shape %s"
                     % (H.shape,))


def frames_json(kind: str, observations, home=None, table: Optional[Dict] = None, arm=None,
                failed: Optional[bool] = None) -> Optional[Dict]:
    """The ``"frames"`` of a Q5 part (see the module doc), or None without any frames.

    kind: "5b" or "5d"; observations: (label, q (5,) [rad], frames (5, 4, 4) or None[, ...])
    tuples, the kinematics readings as :func:`cw1.checking.grade_5b` takes them; home: the
    (5, 4, 4) frames the node sent at the home reading (rotations may be NaN; or (5, 3) origins),
    or None (then a reading of the observations with q = 0, if any); table: the part's table as
    :func:`cw1.checking.diagnose.table_json` gives it (its ``"reference"`` rows, its unit), or
    None; arm: the :class:`cw1.checking.ReferenceArm` (5d's model), failed: whether level (a)
    failed (None: when the table lists differences).

    Returns {"unit", "reference_from", "home", "worst"}: unit 1 or 0.001 (millimetres: the
    student's frames are stored as sent, the errors are of their lengths times unit);
    reference_from "table" (the nearest table level (a) accepts) or "model" (the package's
    model, when level (a) passed or there is no table); home and worst each {"label", "q",
    "student": 5 poses, "reference": 5 poses, "error": {"position" [m], "angle" [rad]}} (the
    largest over the frames; None when not finite), either of them None when there is no such
    reading (no home frames; no reading with all five origins finite).
    """
    if kind not in ("5b", "5d"):
        raise ValueError("kind: expected '5b' or '5d', got %r" % (kind,))
    obs = []
    for o in observations:
        if o[2] is None:
            continue
        F = np.asarray(o[2], dtype=float)
        if F.shape != (FRAME_COUNT, 4, 4):
            raise ValueError("observation %r: expected (5, 4, 4) frames, got shape %s" % (o[0], F.shape))
        obs.append((str(o[0]), np.asarray(o[1], dtype=float).ravel(), F))
    H = _home_frames(home)
    if H is None:
        H = next((F for _, q, F in obs if not np.any(q)), None)
    if H is None and not obs:
        return None
    if failed is None:
        failed = bool(table and table.get("differences"))
    rows = table.get("reference") if isinstance(table, dict) else None
    use_table = bool(failed and rows and reference_frames(rows, np.zeros(FRAME_COUNT)) is not None)
    model = _model(kind, arm)

    def ref(q):
        return reference_frames(rows, q) if use_table else dh.fkine(model, q)

    unit = length_unit(table)
    out = {"unit": unit, "reference_from": "table" if use_table else "model", "home": None, "worst": None}
    zero = np.zeros(FRAME_COUNT)
    if H is not None:
        out["home"] = _reading_json("home", zero, H, ref(zero), unit)
    best = None
    for label, q, F in obs:
        if not np.isfinite(F[:, :3, 3]).all():
            continue
        G = ref(q)
        err = _errors(F, G, unit)
        pos = float(np.nanmax(err[:, 0]))
        ang = _largest(err[:, 1])
        key = (pos > POS_TOL, pos if pos > POS_TOL else (ang if ang is not None else -1.0))
        if best is None or key > best[0]:
            best = (key, label, q, F, G)
    if best is not None:
        out["worst"] = _reading_json(best[1], best[2], best[3], best[4], unit)
    return out


# --------------------------------------------------------------------------------------------
# reading it back
# --------------------------------------------------------------------------------------------
@dataclass
class Reading:
    """One reading of a part's frames: its label, q (5,) [rad], the student's and the
    reference's frames (5, 4, 4) (NaN where unknown), and the largest errors (position [m],
    angle [rad]; None when unknown)."""

    label: str
    q: np.ndarray
    student: np.ndarray
    reference: np.ndarray
    position_error: Optional[float] = None
    angle_error: Optional[float] = None

    @property
    def drawn(self) -> List[int]:
        """The frames (1..5) whose student origin is known."""
        return [i + 1 for i in range(FRAME_COUNT) if np.isfinite(self.student[i, :3, 3]).all()]


@dataclass
class ArmFrames:
    """A part's frames (:func:`read_frames`): home and worst (each a :class:`Reading` or None),
    the unit of the student's lengths and where the reference comes from ("table" or "model")."""

    home: Optional[Reading]
    worst: Optional[Reading]
    unit: float = 1.0
    reference_from: str = "model"

    @property
    def readings(self) -> List[Reading]:
        return [r for r in (self.home, self.worst) if r is not None]


def _finite_or_none(v) -> Optional[float]:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _poses(obj) -> np.ndarray:
    out = np.full((FRAME_COUNT, 4, 4), np.nan)
    out[:, 3] = (0.0, 0.0, 0.0, 1.0)
    if isinstance(obj, list):
        for i, p in enumerate(obj[:FRAME_COUNT]):
            out[i] = pose_matrix(p)
    return out


def _read_reading(obj, default_label) -> Optional[Reading]:
    if not isinstance(obj, dict):
        return None
    q = obj.get("q")
    if not (isinstance(q, list) and len(q) == len(JOINT_NAMES)) or any(_finite_or_none(v) is None for v in q):
        return None
    student = _poses(obj.get("student"))
    if not np.isfinite(student[:, :3, 3]).any():
        return None
    err = obj.get("error") if isinstance(obj.get("error"), dict) else {}
    label = obj.get("label")
    return Reading(label if isinstance(label, str) and label else default_label, np.array(q, dtype=float), student,
                   _poses(obj.get("reference")), _finite_or_none(err.get("position")),
                   _finite_or_none(err.get("angle")))


def read_frames(obj) -> Optional[ArmFrames]:
    """The :class:`ArmFrames` of a part's ``"frames"`` (a dict; or a --json part, a
    :class:`cw1.checking.PartResult` holding one), or None when there is none or neither reading
    has a student origin.  Read tolerantly: a malformed pose gives NaN frames, an unknown key is
    ignored, a reading without five finite q values is left out, a unit that is not 1 or 0.001
    is 1."""
    if isinstance(obj, ArmFrames):
        return obj
    if not isinstance(obj, dict):
        obj = getattr(obj, "frames", None)
    elif "frames" in obj and "home" not in obj and "worst" not in obj:
        obj = obj.get("frames")
    if not isinstance(obj, dict):
        return None
    home, worst = _read_reading(obj.get("home"), "home"), _read_reading(obj.get("worst"), "the worst reading")
    if home is None and worst is None:
        return None
    unit = obj.get("unit")
    source = obj.get("reference_from")
    return ArmFrames(home, worst, 0.001 if unit == 0.001 else 1.0, source if source in ("table", "model") else "model")

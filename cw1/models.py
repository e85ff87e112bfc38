"""The KUKA youBot arm (5 revolute joints) as standard DH models: data only.

* ``YOUBOT_5B``: the simplified arm of the coursework figure; joint readings are the DH joint
  variables themselves (polarity +1, offset 0).
* ``YOUBOT_5D``: derived by hand from the joint origins of the youBot URDF
  (youbot_description, ``youbot_arm_only.urdf.xacro``); joint readings are the URDF joint
  positions (what ``/joint_states`` carries and robot_state_publisher reads), with the URDF limits.
  DH frames 1..3 sit at the origins of arm_link_2..arm_link_4, frame 4 on the axis of
  arm_joint_5, frame 5 equals arm_link_ee (so ``tool`` is the identity).

Conventions are those of :mod:`cw1.dh`: A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i),
theta_i(q) = polarity_i * q_i + offset_i + theta_i; metres, radians.
"""

from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np

from .dh import DHModel

__all__ = ["JOINT_NAMES", "YOUBOT_5B", "YOUBOT_5D", "MODELS", "get_model", "readings_5b"]

_PI = math.pi

#: The /joint_states names of the five arm joints, base to wrist.
JOINT_NAMES = ("arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5")

# Source: the coursework figure of the simplified youBot arm (task 5b).  At zero joint angles all
# frames stack on the base z axis, origins at z = 0.147, 0.302, 0.437, 0.437, 0.655 m.  The
# figure gives no joint limits, so the readings are unbounded.
YOUBOT_5B = DHModel(
    name="youbot_5b",
    joint_names=JOINT_NAMES,
    a=[0.0, 0.155, 0.135, 0.0, 0.0],
    alpha=[-_PI / 2, 0.0, 0.0, -_PI / 2, 0.0],
    d=[0.147, 0.0, 0.0, 0.0, 0.218],
    theta=[0.0, -_PI / 2, 0.0, -_PI / 2, 0.0],
    source="coursework figure, simplified youBot arm (task 5b); frames stacked on the base z axis at q = 0",
)

# Source: joint origins of the youBot URDF (youbot_description youbot_arm_only.urdf.xacro,
# expanded), metres / radians.  Only the values below enter the model:
_J0_Z = 0.030                     # arm_joint_0 (fixed) xyz z;  its x = -0.024 cancels arm_joint_1's x
_J1_Z = 0.096                     # arm_joint_1 xyz z (x = +0.024), axis 0 0 -1
_J1_YAW = 2.9670597283903604      # arm_joint_1 rpy yaw    (170 deg)
_J2_X, _J2_Z = 0.033, 0.019       # arm_joint_2 xyz, axis 0 1 0
_J2_PITCH = -1.1344640137963142   # arm_joint_2 rpy pitch  (-65 deg)
_J3_Z = 0.155                     # arm_joint_3 xyz z, axis 0 1 0
_J3_PITCH = 2.548180707911721     # arm_joint_3 rpy pitch  (146 deg)
_J4_Z = 0.135                     # arm_joint_4 xyz z, axis 0 1 0
_J4_PITCH = -1.7889624832941877   # arm_joint_4 rpy pitch  (-102.5 deg)
_J5_X, _J5_Z = -0.002, 0.130      # arm_joint_5 xyz, axis 0 0 -1
_J5_YAW = 2.9234264970905017      # arm_joint_5 rpy yaw    (167.5 deg)
_EE_Z = 0.055                     # arm_joint_ee (fixed) xyz z

YOUBOT_5D = DHModel(
    name="youbot_5d",
    joint_names=JOINT_NAMES,
    #  a1: joint 2's axis lies 0.033 m from joint 1's axis (the base z axis)
    #  a2, a3: shoulder-elbow and elbow-wrist lengths; a4: lateral offset of the wrist roll axis
    a=[_J2_X, _J3_Z, _J4_Z, abs(_J5_X), 0.0],
    alpha=[-_PI / 2, 0.0, 0.0, -_PI / 2, 0.0],
    #  d1: height of joint 2's axis above base_link (0.145 m); d5: joint 5 -> arm_link_ee (0.185 m)
    d=[_J0_Z + _J1_Z + _J2_Z, 0.0, 0.0, 0.0, _J5_Z + _EE_Z],
    theta=[0.0, 0.0, 0.0, 0.0, 0.0],
    # joints 1 and 5 turn about -z in the URDF; z0 and z4 point along +z of the URDF joint frames
    polarity=[-1.0, 1.0, 1.0, 1.0, -1.0],
    offset=[
        _J1_YAW,                  # x1 radial towards joint 2: theta1 = yaw1 - q1
        _J2_PITCH - _PI / 2,      # x2 along arm_link_2 z:     theta2 = pitch2 + q2 - pi/2
        _J3_PITCH,                # x3 along arm_link_3 z:     theta3 = pitch3 + q3
        _J4_PITCH + 3 * _PI / 2,  # x4 along -arm_link_4 x:    theta4 = pitch4 + q4 - pi/2, wrapped into (-pi, pi]
        _J5_YAW - _PI,            # x5 = arm_link_ee x:        theta5 = yaw5 - q5 - pi
    ],
    # URDF <limit lower upper> of arm_joint_1..5 [rad]
    lower=[0.0, 0.0, -5.183627878423159, 0.0, 0.0],
    upper=[5.899212871740834, 2.705260340591211, 0.0, 3.5779249665883754, 5.8468529941810035],
    source="youBot URDF (youbot_description youbot_arm_only.urdf.xacro) joint origins, "
           "hand-derived standard DH; readings = URDF joint positions",
)

#: Models by short name (read-only mapping).
MODELS = MappingProxyType({"5b": YOUBOT_5B, "5d": YOUBOT_5D})


def get_model(name: str) -> DHModel:
    """The model called ``name``: a key of MODELS ("5b", "5d") or a model name ("youbot_5d").

    Raises ValueError listing the known names otherwise.
    """
    if isinstance(name, str):
        key = name.strip().lower()
        if key in MODELS:
            return MODELS[key]
        for model in MODELS.values():
            if model.name == key:
                return model
    known = ", ".join(list(MODELS) + [m.name for m in MODELS.values()])
    raise ValueError(f"unknown DH model {name!r}; known models: {known}")


def readings_5b(q_5d, lower_5d=YOUBOT_5D.lower, upper_5d=YOUBOT_5D.upper):
    """Readings of the simplified arm (YOUBOT_5B) that give its frames the orientations of YOUBOT_5D's.

    q_5d: URDF readings of arm_joint_1..5 (JOINT_NAMES order) [rad], one reading (5,) or a batch
    (..., 5); any array-like (a tuple, a list).  lower_5d, upper_5d: (5,) limits of those readings
    [rad] (default the URDF limits of YOUBOT_5D); they only choose the whole turn added to each joint.

    Returns ``(q_5b, scale)``: q_5b (same shape as q_5d) [rad], the DH joint variables YOUBOT_5D
    gives for q_5d minus YOUBOT_5B's constant theta (and offset, divided by its polarity),
    ``q_5b = (theta_5d(q_5d) - offset_5b - theta_5b) / polarity_5b``, each joint shifted by the whole
    turn that puts the middle of its range (``lower_5d .. upper_5d`` mapped) in [-pi, pi); and
    scale (5,) = d q_5b / d q_5d (+1 or -1 per joint; multiply joint velocities by it).
    For these readings every 5b frame A1..A5 has the orientation of the 5d frame A1..A5; the
    origins differ only by the two models' link lengths.  q_5d is not checked against the limits
    (a reading outside them maps all the same).  ValueError if q_5d's last axis is not 5 long or the
    limits are not 5 finite numbers each.
    """
    def convert(q):
        theta = YOUBOT_5D.polarity * q + YOUBOT_5D.offset + YOUBOT_5D.theta
        return (theta - YOUBOT_5B.offset - YOUBOT_5B.theta) / YOUBOT_5B.polarity

    q = np.asarray(q_5d, dtype=float)
    if q.ndim == 0 or q.shape[-1] != len(JOINT_NAMES):
        raise ValueError(f"q_5d: expected shape (5,) or (..., 5), got {q.shape}")
    lo, up = np.asarray(lower_5d, dtype=float), np.asarray(upper_5d, dtype=float)
    if lo.shape != (len(JOINT_NAMES),) or up.shape != lo.shape or not np.isfinite([lo, up]).all():
        raise ValueError("lower_5d/upper_5d: expected 5 finite limits each [rad]")
    mid = 0.5 * (convert(lo) + convert(up))
    turns = np.floor((mid + _PI) / (2.0 * _PI))
    scale = YOUBOT_5D.polarity / YOUBOT_5B.polarity
    return convert(q) - 2.0 * _PI * turns, scale

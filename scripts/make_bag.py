#!/usr/bin/env python3
"""Write the bundled joint-state bags of the youBot arm (data/youbot_5d.bag, data/youbot_5b.bag).

Usage (inside ``source env.sh``):

    python scripts/make_bag.py [--model 5d|5b] [--out FILE]

The motion
    PERIOD_S = 24 s sampled at RATE_HZ = 50 Hz (1200 messages per topic, t = 0 ... 23.98 s).
    Every arm joint follows one smooth cosine between 5 % and 95 % of its URDF range,
    ``q(t) = lower + (upper - lower) * (0.5 - 0.45 * cos(2 pi k t / PERIOD_S + phase))``,
    with ``k`` whole cycles per period (ARM_CYCLES) and its own phase (ARM_PHASES): the
    shoulder and the elbow swing nearly in opposition (phases 0.8 pi apart) so that the wrist
    stays at least 0.25 m above base_link.
    Both gripper fingers open and close together (FINGER_CYCLES) between 0.001 m and 0.011 m
    (the URDF's soft limits, inside [0, 0.0115] m).  The motion is periodic, so a bag played
    with ``--loop`` repeats it without a jump.  Velocities are the exact time derivatives.
    The limits (position and velocity) are read from the package's ``urdf/youbot_arm.urdf.xacro``.

Model 5d (default: data/youbot_5d.bag)
    ``/joint_states``: the URDF joint readings (arm_joint_1..5, gripper_finger_joint_l/r), what
    robot_state_publisher and the 5d fkine node read.

Model 5b (default: data/youbot_5b.bag)
    The same motion twice, per stamp:
    ``/joint_states``: the readings of the simplified arm (DH model "5b", zero = arm straight up):
    the DH joint variables the 5d model gives for the URDF readings, minus the 5b model's
    constant theta offsets, ``q_5b = (theta_5d(q) - offset_5b - theta_5b) / polarity_5b``, each
    joint shifted by a whole turn so that the middle of its range lies in [-pi, pi).  Then every
    5b frame Ai has the orientation of the 5d frame Ai; the origins differ only by the two models'
    link lengths (the mapping is ``cw1.models.readings_5b``).  The finger readings are copied.
    ``/youbot/joint_states``: the URDF readings, for robot_state_publisher (cw1q5b.launch remaps it).

Determinism
    Header stamps start at EPOCH_NS (no wall clock), the bag record time of each message is its
    header stamp, records are written in (time, topic) order, header.seq counts from 0 per
    topic, and the chunks are bz2-compressed: on one platform the same arguments always give the
    same bytes.  The cosines and sines come from NumPy and the C library, whose last bits differ
    between releases (Debian 12 against Debian 13: positions and velocities differ by at most
    2e-15), so elsewhere the same messages are written with numbers equal to about 1e-15: the
    committed bags are checked against this script message by message within 1e-12.
"""
import argparse
import math
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:           # run from a source tree without the catkin workspace
    sys.path.append(str(ROOT))

XACRO_FILE = ROOT / "urdf" / "youbot_arm.urdf.xacro"
DATA_DIR = ROOT / "data"

#: Header stamp of the first message [ns since the Unix epoch] (2023-11-14 22:13:20 UTC).
EPOCH_NS = 1_700_000_000 * 10**9
RATE_HZ = 50
PERIOD_S = 24
N_SAMPLES = RATE_HZ * PERIOD_S
STEP_NS = 10**9 // RATE_HZ

ARM_JOINTS = ("arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5")
FINGER_JOINTS = ("gripper_finger_joint_l", "gripper_finger_joint_r")
JOINTS = ARM_JOINTS + FINGER_JOINTS

#: Whole cycles per period and phase [rad] of each arm joint's cosine.
ARM_CYCLES = (1, 1, 1, 2, 2)
ARM_PHASES = (math.pi / 2, 0.8 * math.pi, 0.0, math.pi / 2, math.pi)
#: Fraction of the joint range swept: 5 % .. 95 %.
SWEEP_CENTRE, SWEEP_HALF = 0.5, 0.45
#: Finger opening [m]: between these two values, FINGER_CYCLES times per period.
FINGER_MIN, FINGER_MAX = 0.001, 0.011
FINGER_CYCLES = 3

TOPIC = "/joint_states"
URDF_TOPIC = "/youbot/joint_states"
MODELS = ("5d", "5b")


def default_bag(model):
    """The bundled bag of ``model`` ("5d" or "5b"): ``<repo>/data/youbot_<model>.bag``."""
    return DATA_DIR / f"youbot_{check_model_name(model)}.bag"


def check_model_name(model):
    """``model`` if it is "5d" or "5b"; ValueError otherwise."""
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}, got {model!r}")
    return model


def load_limits(xacro_file=XACRO_FILE):
    """Joint limits of the youBot URDF, expanded from ``xacro_file``.

    Returns ``{joint name: (lower, upper, velocity)}`` for every joint of JOINTS
    [rad, rad/s for the arm; m, m/s for the fingers].  ValueError if one is missing or has no limit.
    """
    import xacro
    from urdf_parser_py.urdf import URDF

    robot = URDF.from_xml_string(xacro.process_file(str(xacro_file)).toxml())
    limits = {}
    for name in JOINTS:
        joint = robot.joint_map.get(name)
        if joint is None or joint.limit is None:
            raise ValueError(f"{xacro_file}: joint {name!r} missing or without <limit>")
        limits[name] = (float(joint.limit.lower), float(joint.limit.upper), float(joint.limit.velocity))
    return limits


def sample_stamps_ns():
    """Header stamps of the samples [int ns], shape (N_SAMPLES,): EPOCH_NS + i / RATE_HZ s."""
    return EPOCH_NS + STEP_NS * np.arange(N_SAMPLES, dtype=np.int64)


def sample_times():
    """Times of the samples since the first one [s], shape (N_SAMPLES,)."""
    return np.arange(N_SAMPLES) / RATE_HZ


def urdf_motion(limits):
    """The motion in URDF readings: (positions, velocities), each (N_SAMPLES, 7), columns JOINTS.

    Arm joints [rad, rad/s], fingers [m, m/s]; see the module docstring.
    """
    t = sample_times()
    omega = 2.0 * math.pi / PERIOD_S
    pos = np.empty((N_SAMPLES, len(JOINTS)))
    vel = np.empty_like(pos)
    for j, name in enumerate(ARM_JOINTS):
        lower, upper, _ = limits[name]
        span = upper - lower
        w = omega * ARM_CYCLES[j]
        phase = w * t + ARM_PHASES[j]
        pos[:, j] = lower + span * (SWEEP_CENTRE - SWEEP_HALF * np.cos(phase))
        vel[:, j] = span * SWEEP_HALF * w * np.sin(phase)
    w = omega * FINGER_CYCLES
    mid, half = (FINGER_MIN + FINGER_MAX) / 2, (FINGER_MAX - FINGER_MIN) / 2
    for j in range(len(ARM_JOINTS), len(JOINTS)):
        pos[:, j] = mid - half * np.cos(w * t)
        vel[:, j] = half * w * np.sin(w * t)
    return pos, vel


def motion(model, limits):
    """The records of one bag: a list of (topic, stamp_ns, names, positions, velocities).

    In (stamp, topic) order; names is a tuple, positions and velocities are (7,) float arrays.
    """
    from cw1.models import readings_5b

    check_model_name(model)
    pos, vel = urdf_motion(limits)
    stamps = sample_stamps_ns()
    streams = [(TOPIC if model == "5d" else URDF_TOPIC, pos, vel)]
    if model == "5b":
        n = len(ARM_JOINTS)
        lower = [limits[name][0] for name in ARM_JOINTS]
        upper = [limits[name][1] for name in ARM_JOINTS]
        q_5b, scale = readings_5b(pos[:, :n], lower, upper)
        pos_5b, vel_5b = pos.copy(), vel.copy()
        pos_5b[:, :n] = q_5b
        vel_5b[:, :n] = vel[:, :n] * scale
        streams.append((TOPIC, pos_5b, vel_5b))
    streams.sort(key=lambda s: s[0])
    return [(topic, int(stamps[i]), JOINTS, p[i], v[i])
            for i in range(N_SAMPLES) for topic, p, v in streams]


def write_bag(path, records):
    """Write ``records`` (from :func:`motion`) as sensor_msgs/JointState to the bag ``path``."""
    import genpy
    import rosbag
    from sensor_msgs.msg import JointState

    seq = {}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with rosbag.Bag(str(tmp), "w", compression=rosbag.Compression.BZ2) as bag:
        for topic, stamp_ns, names, positions, velocities in records:
            msg = JointState()
            msg.header.seq = seq.get(topic, 0)
            seq[topic] = msg.header.seq + 1
            stamp = genpy.Time(stamp_ns // 10**9, stamp_ns % 10**9)
            msg.header.stamp = stamp
            msg.name = list(names)
            msg.position = [float(x) for x in positions]
            msg.velocity = [float(x) for x in velocities]
            bag.write(topic, msg, t=stamp)
    os.replace(tmp, path)


def make_bag(model="5d", out=None, xacro_file=XACRO_FILE):
    """Write the bag of ``model`` to ``out`` (default :func:`default_bag`); returns its path."""
    out = Path(out) if out is not None else default_bag(model)
    write_bag(out, motion(model, load_limits(xacro_file)))
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", choices=MODELS, default="5d",
                        help="5d: URDF readings on /joint_states; 5b: simplified-arm readings on "
                             "/joint_states and URDF readings on /youbot/joint_states (default 5d)")
    parser.add_argument("--out", type=Path, default=None,
                        help="bag file to write (default data/youbot_<model>.bag)")
    args = parser.parse_args(argv)
    out = make_bag(args.model, args.out)
    print(f"{out}: {out.stat().st_size} bytes, {N_SAMPLES} messages per topic, "
          f"{RATE_HZ} Hz, {(N_SAMPLES - 1) / RATE_HZ:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

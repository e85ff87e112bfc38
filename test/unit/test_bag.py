"""Tests of the bundled joint-state bags (data/youbot_5d.bag, data/youbot_5b.bag) and scripts/make_bag.py.

* The committed bags are what the script writes: the script is run into a temporary directory
  and the two files are compared message by message.  Topics, record times, headers (seq,
  stamp, frame_id) and names must be identical, positions and velocities equal within
  RECORD_TOL = 1e-12 (rad, rad/s; m, m/s for the fingers): the cosines and sines come from the
  platform's NumPy and libm, whose last bits differ between Debian releases (Debian 12 against
  13: at most 2e-15), so byte identity with the committed files holds on the platform that
  wrote them only.  On any one platform the script is deterministic: two runs give the same
  bytes.
* The bags are what the launch files need: sensor_msgs/JointState on /joint_states (and, in the
  5b bag, /youbot/joint_states) with the seven youBot joint names, >= 50 Hz for >= 20 s, stamps
  from a fixed epoch equal to the record times.
* The URDF readings stay inside the joint limits of the reference youBot URDF (position and
  velocity), sweep at least 85 % of every arm joint's range, the fingers open and close, the
  joints move out of phase, and the motion is smooth (velocities = finite differences of the
  positions) and periodic (the loop closes).
* The 5b readings move the simplified arm like the real one: its frames A1..A5 (cw1.dh with
  YOUBOT_5B) have the orientations of the reference URDF's links (PyKDL chains built here from
  the reference), and its end-effector is within the two arms' length differences of arm_link_ee.

The reference is ``<repo>/../shared/reference/youbot_arm_reference.urdf`` unless the environment
variable ``CW1_REFERENCE_URDF`` names another file; the tests that need it skip without it.
"""

import importlib.util
import math
import os
from pathlib import Path

import numpy as np
import pytest

rosbag = pytest.importorskip("rosbag", reason="rosbag (Debian python3-rosbag) is needed to read bags")

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "data"
ARM = ["arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4", "arm_joint_5"]
FINGERS = ["gripper_finger_joint_l", "gripper_finger_joint_r"]
NAMES = ARM + FINGERS
BAGS = {"5d": DATA / "youbot_5d.bag", "5b": DATA / "youbot_5b.bag"}
URDF_TOPIC = {"5d": "/joint_states", "5b": "/youbot/joint_states"}
TOPICS = {"5d": ["/joint_states"], "5b": ["/joint_states", "/youbot/joint_states"]}
#: Largest difference allowed between a committed and a regenerated position or velocity.
RECORD_TOL = 1e-12


def _load_make_bag():
    spec = importlib.util.spec_from_file_location("cw1_make_bag", REPO / "scripts" / "make_bag.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


make_bag = _load_make_bag()


def _reference_path():
    env = os.environ.get("CW1_REFERENCE_URDF")
    return Path(env) if env else REPO.parent / "shared" / "reference" / "youbot_arm_reference.urdf"


def read(path):
    """All records of a bag: list of (topic, record time ns, seq, stamp ns, frame_id, names, pos, vel)."""
    out = []
    with rosbag.Bag(str(path)) as bag:
        for topic, msg, t in bag.read_messages():
            out.append((topic, t.to_nsec(), msg.header.seq, msg.header.stamp.to_nsec(),
                        msg.header.frame_id, tuple(msg.name), tuple(msg.position), tuple(msg.velocity)))
    return out


def by_topic(records, topic):
    """(stamps ns (N,), positions (N, 7), velocities (N, 7)) of one topic, in record order."""
    rows = [r for r in records if r[0] == topic]
    return (np.array([r[3] for r in rows], dtype=np.int64),
            np.array([r[6] for r in rows], dtype=float), np.array([r[7] for r in rows], dtype=float))


@pytest.fixture(scope="module", params=["5d", "5b"])
def model(request):
    return request.param


@pytest.fixture(scope="module")
def committed():
    for name, path in BAGS.items():
        if not path.is_file():
            pytest.fail(f"{path} is missing: run scripts/make_bag.py --model {name}")
    return {name: read(path) for name, path in BAGS.items()}


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("bags")
    paths = {}
    for name in BAGS:
        paths[name] = out / f"youbot_{name}.bag"
        assert make_bag.main(["--model", name, "--out", str(paths[name])]) == 0
    return paths


@pytest.fixture(scope="module")
def reference():
    path = _reference_path()
    if not path.is_file():
        pytest.skip(f"reference URDF not found at {path} (set CW1_REFERENCE_URDF)")
    from urdf_parser_py.urdf import URDF
    return URDF.from_xml_string(path.read_text())


# --------------------------------------------------------------------------- the script's output

def record_differences(fresh, committed):
    """(problems, worst): what differs between two lists of :func:`read` records beyond RECORD_TOL.

    Topic, record time, seq, stamp, frame_id and names must be equal; positions and velocities
    may differ by RECORD_TOL each.  ``worst`` is the largest position/velocity difference seen.
    """
    if len(fresh) != len(committed):
        return [f"{len(fresh)} records, committed {len(committed)}"], math.inf
    problems, worst = [], 0.0
    for k, (a, b) in enumerate(zip(fresh, committed)):
        if a[:6] != b[:6]:
            problems.append(f"record {k}: script {a[:6]} vs committed {b[:6]}")
            continue
        for what, x, y in (("positions", a[6], b[6]), ("velocities", a[7], b[7])):
            if len(x) != len(y):
                problems.append(f"record {k}: {len(x)} {what}, committed {len(y)}")
                continue
            err = float(np.max(np.abs(np.subtract(x, y))))
            worst = max(worst, err)
            if not err <= RECORD_TOL:
                problems.append(f"record {k} ({a[0]}, stamp {a[3]}): {what} differ by {err:.3g}:"
                                f" script {list(x)}, committed {list(y)}")
    return problems, worst


def test_committed_bag_equals_script_output_messages(model, committed, regenerated):
    problems, worst = record_differences(read(regenerated[model]), committed[model])
    assert not problems, (f"{BAGS[model]} differs from scripts/make_bag.py --model {model} "
                          f"(tolerance {RECORD_TOL:g}):\n" + "\n".join(problems[:5]))
    print(f"{BAGS[model].name}: {len(committed[model])} records equal, "
          f"positions and velocities within {worst:.3g}")


def test_record_comparison_catches_changes(committed):
    """The comparison is not vacuous: a position moved by 1e-9, a velocity set to NaN, a stamp
    one nanosecond late and a missing record are each reported."""
    base = committed["5d"]
    assert record_differences(list(base), base) == ([], 0.0)
    moved = list(base)
    moved[600] = moved[600][:6] + (tuple(x + 1e-9 * (j == 2) for j, x in enumerate(moved[600][6])),
                                   moved[600][7])
    nan_vel = list(base)
    nan_vel[7] = nan_vel[7][:7] + ((math.nan,) + nan_vel[7][7][1:],)
    late = list(base)
    late[3] = late[3][:3] + (late[3][3] + 1,) + late[3][4:]
    for changed, where in ((moved, "record 600 "), (nan_vel, "record 7 "), (late, "record 3:"),
                           (base[:-1], "records, committed")):
        problems, _ = record_differences(changed, base)
        assert len(problems) == 1 and where in problems[0], problems


def test_script_is_deterministic(tmp_path):
    a, b = tmp_path / "a.bag", tmp_path / "b.bag"
    make_bag.main(["--model", "5b", "--out", str(a)])
    make_bag.main(["--model", "5b", "--out", str(b)])
    assert a.read_bytes() == b.read_bytes()


def test_script_rejects_unknown_model():
    with pytest.raises(ValueError, match="model must be one of"):
        make_bag.motion("5x", {})
    with pytest.raises(SystemExit):
        make_bag.main(["--model", "5x"])


# --------------------------------------------------------------------------- format and timing

def test_topics_types_and_names(model):
    with rosbag.Bag(str(BAGS[model])) as bag:
        info = bag.get_type_and_topic_info().topics
        assert sorted(info) == sorted(TOPICS[model])
        for topic in TOPICS[model]:
            assert info[topic].msg_type == "sensor_msgs/JointState"
        for topic, msg, _ in bag.read_messages():
            assert list(msg.name) == NAMES
            assert len(msg.position) == len(NAMES)
            assert len(msg.velocity) == len(NAMES)
            assert len(msg.effort) == 0
            assert all(math.isfinite(x) for x in msg.position + msg.velocity)


def test_rate_duration_and_stamps(model, committed):
    records = committed[model]
    for topic in TOPICS[model]:
        rows = [r for r in records if r[0] == topic]
        stamps = np.array([r[3] for r in rows], dtype=np.int64)
        steps = np.diff(stamps)
        assert steps.min() > 0, f"{topic}: stamps not strictly increasing"
        assert steps.max() <= 10**9 // 50, f"{topic}: a gap longer than 20 ms (below 50 Hz)"
        assert (stamps[-1] - stamps[0]) / 1e9 >= 20.0, f"{topic}: shorter than 20 s"
        assert [r[1] for r in rows] == [r[3] for r in rows], f"{topic}: record time != header stamp"
        assert [r[2] for r in rows] == list(range(len(rows))), f"{topic}: header.seq not 0, 1, ..."
        assert stamps[0] == make_bag.EPOCH_NS
    # records in time order, the topics of one stamp in name order
    keys = [(r[1], r[0]) for r in records]
    assert keys == sorted(keys)


def test_5b_topics_carry_the_same_stamps_and_fingers(committed):
    s1, p1, v1 = by_topic(committed["5b"], "/joint_states")
    s2, p2, v2 = by_topic(committed["5b"], "/youbot/joint_states")
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(p1[:, 5:], p2[:, 5:])
    np.testing.assert_array_equal(v1[:, 5:], v2[:, 5:])


def test_5d_and_5b_bags_carry_the_same_urdf_motion(committed):
    s1, p1, v1 = by_topic(committed["5d"], "/joint_states")
    s2, p2, v2 = by_topic(committed["5b"], "/youbot/joint_states")
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(v1, v2)


# --------------------------------------------------------------------------- the motion

def _limits(robot):
    out = {}
    for name in NAMES:
        joint = robot.joint_map[name]
        out[name] = (joint.limit.lower, joint.limit.upper, joint.limit.velocity)
    return out


def test_urdf_readings_within_reference_limits(model, committed, reference):
    _, pos, vel = by_topic(committed[model], URDF_TOPIC[model])
    for j, (name, (lower, upper, vmax)) in enumerate(_limits(reference).items()):
        assert pos[:, j].min() >= lower and pos[:, j].max() <= upper, (
            f"{name}: [{pos[:, j].min()}, {pos[:, j].max()}] outside [{lower}, {upper}]")
        assert np.abs(vel[:, j]).max() <= vmax, f"{name}: speed above {vmax}"


def test_urdf_readings_sweep_the_ranges(committed, reference):
    _, pos, _ = by_topic(committed["5d"], "/joint_states")
    limits = _limits(reference)
    for j, name in enumerate(ARM):
        lower, upper, _ = limits[name]
        covered = (pos[:, j].max() - pos[:, j].min()) / (upper - lower)
        assert covered >= 0.85, f"{name} sweeps only {covered:.0%} of its range"
        assert pos[:, j].min() <= lower + 0.1 * (upper - lower)
        assert pos[:, j].max() >= upper - 0.1 * (upper - lower)
    for j, name in enumerate(FINGERS, start=len(ARM)):
        lower, upper, _ = limits[name]
        assert pos[:, j].min() <= lower + 0.2 * (upper - lower), f"{name} never closes"
        assert pos[:, j].max() >= upper - 0.2 * (upper - lower), f"{name} never opens"


def test_joints_move_out_of_phase(committed):
    _, pos, _ = by_topic(committed["5d"], "/joint_states")
    corr = np.corrcoef(pos[:, :len(ARM)].T)
    off_diagonal = np.abs(corr[~np.eye(len(ARM), dtype=bool)])
    assert off_diagonal.max() < 0.9, f"two arm joints move in step:\n{corr}"


def test_motion_is_smooth_and_periodic(model, committed):
    for topic in TOPICS[model]:
        stamps, pos, vel = by_topic(committed[model], topic)
        dt = np.diff(stamps) / 1e9
        # central differences of the positions match the stored velocities
        fd = (pos[2:] - pos[:-2]) / (dt[1:] + dt[:-1])[:, None]
        scale = np.abs(vel).max(axis=0)
        err = np.abs(fd - vel[1:-1]).max(axis=0) / scale
        assert err.max() < 2e-3, f"{topic}: velocities are not the derivative of positions ({err})"
        # bounded acceleration: no jumps anywhere, including across the loop (last -> first)
        step = np.abs(np.diff(pos, axis=0)).max(axis=0)
        wrap = np.abs(pos[0] - pos[-1])
        assert np.all(wrap <= 1.01 * step), f"{topic}: the loop does not close ({wrap} vs {step})"
        acc = np.abs(np.diff(vel, axis=0) / dt[:, None]).max(axis=0)
        assert np.all(acc[:len(ARM)] < 3.0), f"{topic}: arm accelerations {acc} rad/s^2"


# --------------------------------------------------------------------------- 5b readings

def _kdl_chain(robot, tip):
    import PyKDL as kdl
    chain = kdl.Chain()
    for name in robot.get_chain("base_link", tip, links=False):
        joint = robot.joint_map[name]
        xyz = joint.origin.xyz if joint.origin is not None else [0, 0, 0]
        rpy = joint.origin.rpy if joint.origin is not None else [0, 0, 0]
        frame = kdl.Frame(kdl.Rotation.RPY(*rpy), kdl.Vector(*xyz))
        if joint.type == "fixed":
            kjoint = kdl.Joint(joint.name)
        else:   # the axis through the joint origin, in the parent frame (KDL: joint before f_tip)
            kjoint = kdl.Joint(joint.name, frame.p, frame.M * kdl.Vector(*joint.axis), kdl.Joint.RotAxis)
        chain.addSegment(kdl.Segment(joint.child, kjoint, frame))
    return chain


def _kdl_pose(chain, q):
    import PyKDL as kdl
    arr = kdl.JntArray(len(q))
    for i, x in enumerate(q):
        arr[i] = x
    frame = kdl.Frame()
    assert kdl.ChainFkSolverPos_recursive(chain).JntToCart(arr, frame) >= 0
    return (np.array([[frame.M[r, c] for c in range(3)] for r in range(3)]),
            np.array([frame.p[k] for k in range(3)]))


def test_5b_frames_turn_like_the_reference_arm(committed, reference):
    from cw1.dh import fkine_batch_all
    from cw1.models import YOUBOT_5B

    _, q_5b, _ = by_topic(committed["5b"], "/joint_states")
    _, q_urdf, _ = by_topic(committed["5b"], "/youbot/joint_states")
    rng = np.random.default_rng(5)
    rows = np.sort(rng.choice(len(q_5b), size=60, replace=False))
    frames = fkine_batch_all(YOUBOT_5B, q_5b[rows, :len(ARM)])
    # DH frame i of the arm has the orientation of the link frame after joint i+1 (A1..A4:
    # arm_link_2..arm_link_4 and the wrist, up to the fixed DH axis assignment), and A5 that of
    # arm_link_ee: compare A5 directly, the others through the link frames' axes.
    tips = {5: "arm_link_ee", 1: "arm_link_2", 2: "arm_link_3", 3: "arm_link_4"}
    chains = {i: _kdl_chain(reference, tip) for i, tip in tips.items()}
    n_joints = {i: chains[i].getNrOfJoints() for i in tips}
    for k, row in enumerate(rows):
        R_ee, p_ee = _kdl_pose(chains[5], q_urdf[row, :n_joints[5]])
        A5 = frames[k, 4]
        np.testing.assert_allclose(A5[:3, :3], R_ee, atol=1e-9,
                                   err_msg=f"A5 orientation at sample {row}")
        # the two arms differ only in link lengths: the tips stay within 0.07 m
        assert np.linalg.norm(A5[:3, 3] - p_ee) < 0.07
        for i in (1, 2, 3):
            R_link, _ = _kdl_pose(chains[i], q_urdf[row, :n_joints[i]])
            # joint i+1 turns about the link frame's y axis: the DH z_i axis
            np.testing.assert_allclose(frames[k, i - 1][:3, 2] @ R_link[:, 1], 1.0, atol=1e-9)


def test_5b_zero_is_the_arm_straight_up():
    from cw1.dh import fkine
    from cw1.models import YOUBOT_5B, YOUBOT_5D, readings_5b

    # the URDF readings of the straight-up pose (all link frames parallel to base_link)
    candle = np.radians([170.0, 65.0, -146.0, 102.5, 167.5])
    q_5b, scale = readings_5b(candle, YOUBOT_5D.lower, YOUBOT_5D.upper)
    np.testing.assert_allclose(q_5b[:4], 0.0, atol=1e-12)
    origins = fkine(YOUBOT_5B, q_5b)[:, :3, 3]
    np.testing.assert_allclose(origins[:, :2], 0.0, atol=1e-12)
    np.testing.assert_array_equal(scale, YOUBOT_5D.polarity)

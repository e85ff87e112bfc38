"""Tests of cw1.rotations against scipy and an independent 50-digit mpmath reference.

The mpmath reference below is written from the textbook definitions (Hamilton
product, quaternion-to-matrix formula, Euler angles by asin/atan2 of matrix
entries, 2 acos(w) for the rotation angle) and evaluated at 50 significant
digits, where those formulas are accurate even in the cases where they fail in
double precision.  It shares no code with the library.
"""
import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy_ref import Rotation, rotation_as_matrix, rotation_from_matrix

from cw1 import rotations as rot

SEED = 20241108
PI = math.pi
HALF_PI = math.pi / 2

MP = mpmath.MPContext()
MP.dps = 50

COMPOSITION_TOL = 1e-14     # max entry |R(x, y, z) - R(q)|
ANGLE_TOL = 1e-12           # Euler angles away from gimbal lock, and matrix_to_quat
ROTVEC_REL_TOL = 1e-12      # relative error of the rotation vector (the issue asks 1e-9)

HYPOTHESIS = settings(max_examples=300, deadline=None, derandomize=True, database=None)


# ---------------------------------------------------------------------------
# Independent high-precision reference
# ---------------------------------------------------------------------------

def mp_unit(q):
    """Float quaternion (x, y, z, w) -> normalised 50-digit quaternion."""
    v = [MP.mpf(float(c)) for c in q]
    n = MP.sqrt(MP.fsum(c * c for c in v))
    return [c / n for c in v]


def mp_qmul(p, q):
    """Hamilton product of (x, y, z, w) quaternions."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return [pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz]


def mp_axis_angle_quat(axis, angle):
    k = [MP.mpf(float(c)) for c in axis]
    n = MP.sqrt(MP.fsum(c * c for c in k))
    h = MP.mpf(angle) / 2
    s = MP.sin(h)
    return [c / n * s for c in k] + [MP.cos(h)]


def mp_zyx_quat(x, y, z):
    """Quaternion of Rz(z) Ry(y) Rx(x), angles given as mpf or float."""
    qz = mp_axis_angle_quat((0, 0, 1), z)
    qy = mp_axis_angle_quat((0, 1, 0), y)
    qx = mp_axis_angle_quat((1, 0, 0), x)
    return mp_qmul(mp_qmul(qz, qy), qx)


def mp_matrix(q):
    """Rotation matrix of a (normalised here) quaternion (x, y, z, w): rotate each basis vector."""
    x, y, z, w = mp_unit(q) if not isinstance(q[0], mpmath.ctx_mp_python.mpf) else q
    qc = [-x, -y, -z, w]
    cols = []
    for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):
        r = mp_qmul(mp_qmul([x, y, z, w], [MP.mpf(c) for c in e] + [MP.mpf(0)]), qc)
        cols.append(r[:3])
    return [[cols[j][i] for j in range(3)] for i in range(3)]


def mp_elementary(axis, angle):
    c, s = MP.cos(angle), MP.sin(angle)
    one, zero = MP.mpf(1), MP.mpf(0)
    if axis == "x":
        return MP.matrix([[one, zero, zero], [zero, c, -s], [zero, s, c]])
    if axis == "y":
        return MP.matrix([[c, zero, s], [zero, one, zero], [-s, zero, c]])
    return MP.matrix([[c, -s, zero], [s, c, zero], [zero, zero, one]])


def mp_zyx_matrix(angles):
    x, y, z = (MP.mpf(float(a)) for a in angles)
    m = mp_elementary("z", z) * mp_elementary("y", y) * mp_elementary("x", x)
    return [[m[i, j] for j in range(3)] for i in range(3)]


def mp_zyx_angles(q):
    """Textbook Z-Y-X angles of R(q): y = asin(-R31), x = atan2(R32, R33), z = atan2(R21, R11)."""
    r = mp_matrix(q)
    return MP.atan2(r[2][1], r[2][2]), MP.asin(-r[2][0]), MP.atan2(r[1][0], r[0][0])


def mp_rotvec(q):
    """theta k with theta = 2 acos(w) after making w >= 0 (accurate at 50 digits)."""
    x, y, z, w = mp_unit(q)
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    s = MP.sqrt(1 - w * w)
    if s == 0:
        return [MP.mpf(0)] * 3
    theta = 2 * MP.acos(w)
    return [theta * c / s for c in (x, y, z)]


def to_float_quat(q_mp):
    return np.array([float(c) for c in q_mp])


def max_abs_diff(a, b_mp):
    """max |a - b| with a float (nested) sequence and b an mpf (nested) sequence."""
    a = np.asarray(a, dtype=float).ravel()
    b = np.array(b_mp, dtype=object).ravel()
    return max(float(abs(MP.mpf(float(ai)) - bi)) for ai, bi in zip(a, b))


def angle_diff(a, b_mp):
    """|a - b| modulo 2 pi for a float and an mpf angle."""
    d = MP.mpf(float(a)) - b_mp
    d = d - 2 * MP.pi * MP.nint(d / (2 * MP.pi))
    return float(abs(d))


def random_quats(rng, n):
    return rng.normal(size=(n, 4))


def random_axis(rng):
    k = rng.normal(size=3)
    return k / np.linalg.norm(k)


def mp_norm(v):
    """The Euclidean norm of a float vector, to 50 digits (exact to far below a double's rounding)."""
    return MP.sqrt(MP.fsum(MP.mpf(float(c)) ** 2 for c in v))


def composition_error(q):
    """max entry |zyx_to_matrix(quat_to_zyx(q)) - quat_to_matrix(q)| (works on batches)."""
    return np.abs(rot.zyx_to_matrix(rot.quat_to_zyx(q)) - rot.quat_to_matrix(q)).max()


def canonical(q):
    """Reference canonical sign for a float quaternion: w > 0, else first non-zero positive."""
    q = np.asarray(q, dtype=float)
    for c in (q[3], q[0], q[1], q[2]):
        if c != 0:
            return q if c > 0 else -q
    return q


# Edge-case quaternions: gimbal lock, tiny angles, angles near and at pi.
GIMBAL_OFFSETS = [0.0, 1e-12, -1e-12, 1e-7, -1e-7]
TINY_ANGLES = [1e-15, 1e-13, 1e-11, 1e-9, 1e-7]
NEAR_PI_ANGLES = [PI - 1e-7, PI - 1e-12, PI]


def gimbal_quats():
    """(pitch, quaternion) near +-90 deg pitch; the pitch offset points into and out of the range."""
    rng = np.random.default_rng(SEED + 1)
    out = []
    for sign in (1, -1):
        for off in GIMBAL_OFFSETS:
            pitch = sign * (MP.pi / 2) + off
            for x, z in list(rng.uniform(-PI, PI, size=(6, 2))) + [(0.3, 0.5), (PI, -PI), (3.1, -3.1)]:
                out.append((sign, off, to_float_quat(mp_zyx_quat(MP.mpf(x), pitch, MP.mpf(z)))))
    return out


def edge_quats():
    rng = np.random.default_rng(SEED + 2)
    qs = [q for _, _, q in gimbal_quats()]
    axes = [np.array(a, dtype=float) for a in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (-1, 2, -3))]
    axes += [random_axis(rng) for _ in range(4)]
    for k in axes:
        for theta in TINY_ANGLES + NEAR_PI_ANGLES + [0.0, 1.0, PI + 1e-7]:
            qs.append(to_float_quat(mp_axis_angle_quat(k, theta)))
    qs.append(np.array([0.0, 0.0, 0.0, 1.0]))
    qs.append(np.array([0.0, math.sin(PI / 4), 0.0, math.cos(PI / 4)]))    # pitch 90 deg in floats
    return np.array(qs)


EDGE_QUATS = edge_quats()


# ---------------------------------------------------------------------------
# check_quaternion
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("scale", [5e-324, 1e-300, 1e-160, 1e-3, 1.0, 1e3, 1e160, 1e300, 1.7e308])
def test_check_quaternion_normalises_any_finite_scale(scale):
    rng = np.random.default_rng(SEED)
    for q in random_quats(rng, 20):
        q = q / np.abs(q).max()           # largest |component| 1, so scaling stays finite
        scaled = q * scale
        if not np.any(scaled):
            continue
        u = rot.check_quaternion(scaled)
        assert u.shape == (4,)
        assert max_abs_diff(u, mp_unit(scaled)) <= 4e-16


def test_check_quaternion_subnormal_direction_is_kept():
    u = rot.check_quaternion((5e-324, 0.0, -5e-324, 0.0))
    np.testing.assert_allclose(u, [math.sqrt(0.5), 0.0, -math.sqrt(0.5), 0.0], rtol=0, atol=2e-16)


def test_check_quaternion_keeps_the_sign_and_accepts_sequences_and_arrays():
    q = (0.1, -0.2, 0.3, -0.9)
    expected = np.array(q) / np.linalg.norm(q)
    for form in (q, list(q), np.array(q), np.array(q).reshape(4, 1)[:, 0]):
        np.testing.assert_allclose(rot.check_quaternion(form), expected, rtol=0, atol=2e-16)
    np.testing.assert_allclose(rot.check_quaternion((0, 0, 0, 2)), [0, 0, 0, 1], rtol=0, atol=0)


def test_check_quaternion_batch():
    rng = np.random.default_rng(SEED)
    q = random_quats(rng, 50)
    q[3] *= 1e-300
    q[7] *= 1e300
    u = rot.check_quaternion(q)
    assert u.shape == (50, 4)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, rtol=0, atol=4e-16)
    for qi, ui in zip(q, u):
        assert max_abs_diff(ui, mp_unit(qi)) <= 4e-16
    assert rot.check_quaternion(np.empty((0, 4))).shape == (0, 4)


def test_check_quaternion_does_not_modify_its_input():
    q = np.array([[1.0, 2.0, 3.0, -4.0], [1e-300, 0.0, 0.0, -1e-300]])
    keep = q.copy()
    rot.check_quaternion(q)
    rot.quat_to_zyx(q)
    rot.quat_to_rotvec(q)
    np.testing.assert_array_equal(q, keep)


BAD_QUATERNIONS = [
    ((0.0, 0.0, 0.0, 0.0), "quaternion has zero norm"),
    ([0, 0, 0, 0], "quaternion has zero norm"),
    (np.zeros(4), "quaternion has zero norm"),
    ((0.0, -0.0, 0.0, -0.0), "quaternion has zero norm"),
    ((math.nan, 0.0, 0.0, 1.0), "quaternion has non-finite components"),
    ((0.0, 0.0, 1.0, math.inf), "quaternion has non-finite components"),
    (np.array([0.0, -math.inf, 0.0, 1.0]), "quaternion has non-finite components"),
    ((math.nan,) * 4, "quaternion has non-finite components"),
    ((1e308, 1e308, math.inf, 1.0), "quaternion has non-finite components"),
    ((0.0, 0.0, 1.0), r"quaternion must have 4 components, got 3"),
    ([1.0, 0.0, 0.0, 0.0, 0.0], r"quaternion must have 4 components, got 5"),
    (np.zeros(3), r"quaternion must have 4 components, got 3"),
    ([], r"quaternion must have 4 components, got 0"),
    (np.ones((5, 3)), r"quaternion must have 4 components, got 3"),
    (np.ones((2, 2, 4)), r"shape \(4,\) or \(N, 4\)"),
    (1.0, r"shape \(4,\) or \(N, 4\)"),
    (("a", "b", "c", "d"), "quaternion must be numbers"),
    (np.array([1j, 0, 0, 1]), "complex"),
    (np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]]), "quaternion has zero norm at row 1"),
    (np.array([[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0], [0.0, math.nan, 0.0, 1.0]]),
     "quaternion has non-finite components at row 2"),
]


@pytest.mark.parametrize("function", [rot.check_quaternion, rot.quat_to_matrix, rot.quat_to_zyx,
                                      rot.quat_to_rotvec])
@pytest.mark.parametrize("bad, message", BAD_QUATERNIONS)
def test_bad_quaternions_are_rejected(function, bad, message):
    with pytest.raises(ValueError, match=message):
        function(bad)


# ---------------------------------------------------------------------------
# check_rotation_matrix
# ---------------------------------------------------------------------------

def test_check_rotation_matrix_accepts_all_layouts():
    rng = np.random.default_rng(SEED)
    m = rotation_as_matrix(Rotation.from_quat(random_quats(rng, 6)))
    for form in (m[0], m[0].ravel(), tuple(m[0].ravel()), list(m[0].ravel()), m[0].tolist()):
        out = rot.check_rotation_matrix(form)
        assert out.shape == (3, 3)
        np.testing.assert_array_equal(out, m[0])
    np.testing.assert_array_equal(rot.check_rotation_matrix(m), m)
    np.testing.assert_array_equal(rot.check_rotation_matrix(m.reshape(6, 9)), m)
    assert rot.check_rotation_matrix(np.empty((0, 9))).shape == (0, 3, 3)


def perturbed_rotation(size):
    """A rotation plus a symmetric perturbation; returns (matrix, its max |R^T R - I|)."""
    rng = np.random.default_rng(SEED + 3)
    r = rotation_as_matrix(Rotation.from_quat(rng.normal(size=4)))
    e = rng.normal(size=(3, 3))
    m = r @ (np.eye(3) + size * (e + e.T) / np.abs(e + e.T).max() / 2)
    return m, np.abs(m.T @ m - np.eye(3)).max()


def test_matrix_orthonormal_within_tolerance_is_accepted():
    m, err = perturbed_rotation(4e-7)
    assert 1e-7 < err < 1e-6
    np.testing.assert_array_equal(rot.check_rotation_matrix(m), m)
    q = rot.matrix_to_quat(m)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-15
    assert np.abs(rot.quat_to_matrix(q) - m).max() < 1e-6


def test_matrix_not_orthonormal_is_rejected_with_its_error():
    for size in (1.6e-6, 3.2e-3 / 2, 0.5):
        m, err = perturbed_rotation(size)
        assert err > 1e-6
        expected = rf"rotation matrix is not orthonormal \(max \|R\^T R - I\| = {err:.1e} > 1e-06\)"
        for form in (m, tuple(m.ravel())):
            with pytest.raises(ValueError, match=expected):
                rot.check_rotation_matrix(form)
        with pytest.raises(ValueError, match=r"rotation matrix at row 1 is not orthonormal"):
            rot.matrix_to_quat(np.stack([np.eye(3), m]))


BAD_MATRICES = [
    (list(range(8)), r"rotation matrix: expected 9 numbers, got 8"),
    (np.zeros(10), r"rotation matrix: expected 9 numbers, got 10"),
    ((), r"rotation matrix: expected 9 numbers, got 0"),
    (np.zeros((4, 8)), r"rotation matrix: expected 9 numbers, got 8"),
    (np.zeros((3, 4)), r"rotation matrix: expected 9 numbers, got 4"),
    (np.zeros((2, 3, 4)), r"rotation matrix: expected 9 numbers.*got shape \(2, 3, 4\)"),
    ([1, 0, 0, 0, 1, 0, 0, 0, math.nan], "rotation matrix has non-finite entries"),
    ([[1, 0, 0], [0, math.inf, 0], [0, 0, 1]], "rotation matrix has non-finite entries"),
    (np.stack([np.eye(3), np.full((3, 3), math.nan)]), "rotation matrix has non-finite entries at row 1"),
    (np.diag([1.0, 1.0, -1.0]), r"rotation matrix is a reflection \(det = -1\)"),
    (-np.eye(3), r"rotation matrix is a reflection \(det = -1\)"),
    ((0, 1, 0, 1, 0, 0, 0, 0, 1), r"rotation matrix is a reflection \(det = -1\)"),
    (np.stack([np.eye(3), np.eye(3), -np.eye(3)]), r"rotation matrix at row 2 is a reflection \(det = -1\)"),
    (np.zeros(9), r"not orthonormal \(max \|R\^T R - I\| = 1\.0e\+00 > 1e-06\)"),
    (2 * np.eye(3), r"not orthonormal \(max \|R\^T R - I\| = 3\.0e\+00 > 1e-06\)"),
    (["a"] * 9, "rotation matrix must be numbers"),
]


@pytest.mark.parametrize("function", [rot.check_rotation_matrix, rot.matrix_to_quat, rot.matrix_to_zyx])
@pytest.mark.parametrize("bad, message", BAD_MATRICES)
def test_bad_matrices_are_rejected(function, bad, message):
    with pytest.raises(ValueError, match=message):
        function(bad)


# ---------------------------------------------------------------------------
# Euler-angle and rotation-vector validators
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("function, what", [(rot.zyx_to_matrix, "Z-Y-X angles"), (rot.zyx_to_quat, "Z-Y-X angles"),
                                            (rot.check_zyx, "Z-Y-X angles"),
                                            (rot.rotvec_to_quat, "rotation vector"),
                                            (rot.rotvec_to_matrix, "rotation vector"),
                                            (rot.check_rotvec, "rotation vector")])
def test_bad_vectors_are_rejected(function, what):
    with pytest.raises(ValueError, match=f"{what} must have 3 components, got 2"):
        function((0.1, 0.2))
    with pytest.raises(ValueError, match=f"{what} must have 3 components, got 4"):
        function(np.zeros((7, 4)))
    with pytest.raises(ValueError, match=f"{what} has non-finite components"):
        function((0.1, math.nan, 0.3))
    with pytest.raises(ValueError, match=f"{what} has non-finite components at row 1"):
        function(np.array([[0.0, 0.0, 0.0], [math.inf, 0.0, 0.0]]))
    with pytest.raises(ValueError, match=r"shape \(3,\) or \(N, 3\)"):
        function(np.zeros((2, 2, 3)))


def test_vector_validators_return_float_copies():
    np.testing.assert_array_equal(rot.check_zyx([1, 2, 3]), [1.0, 2.0, 3.0])
    v = np.arange(12.0).reshape(4, 3)
    out = rot.check_rotvec(v)
    np.testing.assert_array_equal(out, v)
    assert out is not v


# ---------------------------------------------------------------------------
# quat_to_matrix
# ---------------------------------------------------------------------------

def test_quat_to_matrix_matches_mpmath_and_scipy():
    rng = np.random.default_rng(SEED)
    q = np.concatenate([random_quats(rng, 200), EDGE_QUATS])
    m = rot.quat_to_matrix(q)
    assert m.shape == (len(q), 3, 3)
    worst = max(max_abs_diff(mi, mp_matrix(qi)) for qi, mi in zip(q, m))
    assert worst <= 2e-15
    np.testing.assert_allclose(m, rotation_as_matrix(Rotation.from_quat(q)), rtol=0, atol=2e-15)


def test_quat_to_matrix_q_and_minus_q():
    rng = np.random.default_rng(SEED)
    for q in list(random_quats(rng, 20)) + list(EDGE_QUATS[:20]):
        np.testing.assert_array_equal(rot.quat_to_matrix(q), rot.quat_to_matrix(-q))


# ---------------------------------------------------------------------------
# quat_to_zyx
# ---------------------------------------------------------------------------

def test_quat_to_zyx_angles_match_mpmath_away_from_gimbal_lock():
    rng = np.random.default_rng(SEED)
    q = random_quats(rng, 300)
    angles = rot.quat_to_zyx(q)
    checked = 0
    for qi, ai in zip(q, angles):
        ref = mp_zyx_angles(qi)
        if abs(ref[1]) > MP.pi / 2 - MP.mpf("1e-3"):
            continue
        checked += 1
        assert max(angle_diff(a, r) for a, r in zip(ai, ref)) <= ANGLE_TOL
    assert checked > 250


def test_quat_to_zyx_matches_scipy_away_from_gimbal_lock():
    rng = np.random.default_rng(SEED)
    q = random_quats(rng, 2000)
    angles = rot.quat_to_zyx(q)
    away = np.abs(angles[:, 1]) < HALF_PI - 1e-3
    ref = Rotation.from_quat(q[away]).as_euler("ZYX")[:, ::-1]
    d = angles[away] - ref
    d -= 2 * PI * np.round(d / (2 * PI))
    assert np.abs(d).max() <= 1e-10


def test_quat_to_zyx_composition_matches_quaternion_matrix():
    rng = np.random.default_rng(SEED)
    q = np.concatenate([random_quats(rng, 20000), EDGE_QUATS])
    assert composition_error(q) <= COMPOSITION_TOL


def test_quat_to_zyx_composition_against_mpmath_matrix():
    """R(x, y, z), evaluated at 50 digits from the returned angles, equals R(q) to 1e-14."""
    rng = np.random.default_rng(SEED)
    q = np.concatenate([random_quats(rng, 50), EDGE_QUATS])
    for qi, ai in zip(q, rot.quat_to_zyx(q)):
        r_q = mp_matrix(qi)
        r_a = mp_zyx_matrix(ai)
        err = max(float(abs(r_q[i][j] - r_a[i][j])) for i in range(3) for j in range(3))
        assert err <= COMPOSITION_TOL, (qi, ai, err)


def test_quat_to_zyx_ranges():
    rng = np.random.default_rng(SEED)
    q = np.concatenate([random_quats(rng, 5000), EDGE_QUATS])
    a = rot.quat_to_zyx(q)
    assert np.all(np.abs(a[:, [0, 2]]) <= PI)
    assert np.all(np.abs(a[:, 1]) <= HALF_PI)


@pytest.mark.parametrize("sign", [1, -1])
@pytest.mark.parametrize("offset", GIMBAL_OFFSETS)
def test_quat_to_zyx_at_and_near_gimbal_lock(sign, offset):
    """Pitch within 0, 1e-12 and 1e-7 of +-90 deg: matrix to 1e-14, pitch and the defined combination to 1e-12."""
    cases = [q for s, off, q in gimbal_quats() if s == sign and off == offset]
    assert len(cases) == 9
    for q in cases:
        x, y, z = rot.quat_to_zyx(q)
        rx, ry, rz = mp_zyx_angles(q)
        assert composition_error(q) <= COMPOSITION_TOL
        assert angle_diff(y, ry) <= ANGLE_TOL
        # y = +pi/2 fixes z - x, y = -pi/2 fixes z + x; those are well conditioned.
        combined, ref_combined = (z - x, rz - rx) if sign > 0 else (z + x, rz + rx)
        if offset == 0.0:
            # Exactly at the lock the entries that give x and z alone vanish, and
            # R12 = -sin(z - x), R22 = cos(z - x) (y = pi/2) or
            # R12 = -sin(z + x), R22 = cos(z + x) (y = -pi/2).
            r = mp_matrix(q)
            assert abs(r[2][1]) < 1e-40 and abs(r[2][2]) < 1e-40
            ref_combined = MP.atan2(-r[0][1], r[1][1])
        assert angle_diff(combined, ref_combined) <= ANGLE_TOL
        assert abs(y) <= HALF_PI
        if offset == 0.0:
            assert x == 0.0
            assert y == sign * HALF_PI


def test_quat_to_zyx_gimbal_lock_reports_x_zero():
    c = math.cos(PI / 4)
    np.testing.assert_array_equal(rot.quat_to_zyx((0.0, c, 0.0, c)), [0.0, HALF_PI, 0.0])
    np.testing.assert_array_equal(rot.quat_to_zyx((0.0, -c, 0.0, c)), [0.0, -HALF_PI, 0.0])
    # pitch +90 deg, z - x = 0.4
    q = to_float_quat(mp_zyx_quat(MP.mpf("0.1"), MP.pi / 2, MP.mpf("0.5")))
    x, y, z = rot.quat_to_zyx(q)
    assert (x, y) == (0.0, HALF_PI)
    assert abs(z - 0.4) <= 1e-15


def test_quat_to_zyx_does_better_than_the_textbook_asin_formula_at_gimbal_lock():
    """The composition check is sharp: the coursework's asin formula fails it at the lock."""
    def textbook(q):
        x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
        return (math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
                math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x)))),
                math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
    worst_textbook = max(np.abs(rot.zyx_to_matrix(textbook(q)) - rot.quat_to_matrix(q)).max()
                         for s, off, q in gimbal_quats() if off == 0.0)
    worst_library = max(composition_error(q) for s, off, q in gimbal_quats() if off == 0.0)
    assert worst_textbook > 1e-3
    assert worst_library <= COMPOSITION_TOL


def test_quat_to_zyx_q_and_minus_q_give_identical_angles():
    rng = np.random.default_rng(SEED)
    q = np.concatenate([random_quats(rng, 500), EDGE_QUATS, [[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, 1, -0.0]]])
    np.testing.assert_array_equal(rot.quat_to_zyx(q), rot.quat_to_zyx(-q))
    for qi in q[:50]:
        np.testing.assert_array_equal(rot.quat_to_zyx(qi), rot.quat_to_zyx(-qi))


@pytest.mark.parametrize("scale", [1e-300, 1e-3, 1e-1, 7.0, 1e3, 1e300])
def test_quat_to_zyx_is_scale_invariant(scale):
    rng = np.random.default_rng(SEED)
    q = random_quats(rng, 300)
    a1 = rot.quat_to_zyx(q)
    a2 = rot.quat_to_zyx(q * scale)
    away = np.abs(a1[:, 1]) < HALF_PI - 1e-3
    d = a1 - a2
    d -= 2 * PI * np.round(d / (2 * PI))
    assert np.abs(d[away]).max() <= 1e-14
    assert composition_error(EDGE_QUATS * scale) <= COMPOSITION_TOL


@HYPOTHESIS
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=4, max_size=4)
       .filter(lambda c: any(v != 0.0 for v in c)))
def test_property_any_finite_nonzero_quaternion_gives_consistent_angles(q):
    x, y, z = rot.quat_to_zyx(q)
    assert abs(x) <= PI and abs(z) <= PI and abs(y) <= HALF_PI
    assert composition_error(q) <= COMPOSITION_TOL


# ---------------------------------------------------------------------------
# quat_to_rotvec
# ---------------------------------------------------------------------------

def rotvec_rel_error(v, q):
    ref = mp_rotvec(q)
    norm = MP.sqrt(MP.fsum(c * c for c in ref))
    diff = MP.sqrt(MP.fsum((MP.mpf(float(a)) - b) ** 2 for a, b in zip(v, ref)))
    return float(diff / norm) if norm else float(diff)


def test_quat_to_rotvec_matches_mpmath():
    rng = np.random.default_rng(SEED)
    q = random_quats(rng, 300)
    v = rot.quat_to_rotvec(q)
    assert max(rotvec_rel_error(vi, qi) for qi, vi in zip(q, v)) <= ROTVEC_REL_TOL


@pytest.mark.parametrize("theta", TINY_ANGLES + [1e-300, 5e-324])
def test_quat_to_rotvec_tiny_angles(theta):
    rng = np.random.default_rng(SEED)
    for k in [np.array([1.0, 0, 0]), np.array([0.0, 0, -1])] + [random_axis(rng) for _ in range(10)]:
        q = to_float_quat(mp_axis_angle_quat(k, theta))
        if not np.any(q[:3]):
            continue
        for qq in (q, -q, 1e3 * q, 1e-3 * q):
            v = rot.quat_to_rotvec(qq)
            assert rotvec_rel_error(v, qq) <= ROTVEC_REL_TOL
            assert rotvec_rel_error(rot.quat_to_rotvec(qq[None, :])[0], qq) <= ROTVEC_REL_TOL


def test_quat_to_rotvec_identity_is_zero():
    np.testing.assert_array_equal(rot.quat_to_rotvec((0.0, 0.0, 0.0, 1.0)), [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(rot.quat_to_rotvec((0.0, 0.0, 0.0, -3.0)), [0.0, 0.0, 0.0])


@pytest.mark.parametrize("theta", [PI - 1e-7, PI - 1e-12, PI, PI + 1e-12, PI + 1e-7])
def test_quat_to_rotvec_near_pi(theta):
    rng = np.random.default_rng(SEED)
    for k in [np.array([1.0, 0, 0]), np.array([0, 1.0, 1.0])] + [random_axis(rng) for _ in range(10)]:
        q = to_float_quat(mp_axis_angle_quat(k, theta))
        v = rot.quat_to_rotvec(q)
        assert rotvec_rel_error(v, q) <= ROTVEC_REL_TOL
        assert np.linalg.norm(v) <= PI + 4e-16
        np.testing.assert_array_equal(v, rot.quat_to_rotvec(-q))


def test_quat_to_rotvec_at_pi_first_nonzero_component_positive():
    for axis in ((1.0, 0, 0), (0, -1.0, 0), (0, 0, -2.0), (-1.0, 2.0, 0), (0, -3.0, 4.0), (-0.0, 0, -1.0)):
        k = np.array(axis) / np.linalg.norm(axis)
        expected = PI * (k if k[np.flatnonzero(k)[0]] > 0 else -k)
        for q in (np.r_[k, 0.0], np.r_[-k, 0.0], np.r_[-k, -0.0]):
            v = rot.quat_to_rotvec(q)
            np.testing.assert_allclose(v, expected, rtol=0, atol=1e-15)
            assert v[np.flatnonzero(v)[0]] > 0
            np.testing.assert_array_equal(rot.quat_to_rotvec(q[None, :])[0], v)


def test_quat_to_rotvec_matches_scipy():
    rng = np.random.default_rng(SEED)
    q = random_quats(rng, 2000)
    np.testing.assert_allclose(rot.quat_to_rotvec(q), Rotation.from_quat(q).as_rotvec(), rtol=0, atol=4e-15)


def test_quat_to_rotvec_q_and_minus_q_and_scale():
    rng = np.random.default_rng(SEED)
    q = np.concatenate([random_quats(rng, 500), EDGE_QUATS])
    v = rot.quat_to_rotvec(q)
    np.testing.assert_array_equal(v, rot.quat_to_rotvec(-q))
    for scale in (1e-3, 1e3, 1e-300, 1e300):
        np.testing.assert_allclose(rot.quat_to_rotvec(q * scale), v, rtol=0, atol=2e-15)
    assert np.all(np.linalg.norm(v, axis=1) <= PI + 4e-16)


@HYPOTHESIS
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=4, max_size=4)
       .filter(lambda c: any(v != 0.0 for v in c)))
def test_property_rotation_vector_round_trip(q):
    v = rot.quat_to_rotvec(q)
    assert mp_norm(v) <= MP.mpf(PI)
    assert np.abs(rot.rotvec_to_matrix(v) - rot.quat_to_matrix(q)).max() <= COMPOSITION_TOL


# ---------------------------------------------------------------------------
# matrix_to_quat
# ---------------------------------------------------------------------------

def quat_error(q, ref_mp):
    """Distance of q to the mpf reference, up to the sign (rotations near pi have w ~ 0)."""
    ref = [c for c in ref_mp]
    return min(max_abs_diff(q, ref), max_abs_diff(-np.asarray(q), ref))


def matrix_from_mp_quat(q_mp):
    return np.array([[float(c) for c in row] for row in mp_matrix(q_mp)])


def matrix_edge_cases():
    """(reference 50-digit quaternion, float matrix) for angles 0, tiny, 1, near pi and pi."""
    rng = np.random.default_rng(SEED + 4)
    axes = [np.array(a, dtype=float) for a in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1), (1, -1, 0))]
    axes += [random_axis(rng) for _ in range(6)]
    out = []
    for k in axes:
        for theta in [0.0] + TINY_ANGLES + [0.5, 2.0] + NEAR_PI_ANGLES:
            q_mp = mp_axis_angle_quat(k, theta)
            out.append((q_mp, matrix_from_mp_quat(q_mp)))
    return out


def test_matrix_to_quat_matches_mpmath():
    rng = np.random.default_rng(SEED)
    cases = matrix_edge_cases()
    for q in random_quats(rng, 200):
        q_mp = mp_unit(q)
        cases.append((q_mp, matrix_from_mp_quat(q_mp)))
    batch = rot.matrix_to_quat(np.array([m for _, m in cases]))
    for (q_mp, m), qb in zip(cases, batch):
        q = rot.matrix_to_quat(m)
        assert quat_error(q, q_mp) <= ANGLE_TOL
        assert quat_error(qb, q_mp) <= ANGLE_TOL
        assert q[3] >= 0.0 and qb[3] >= 0.0
        assert abs(np.linalg.norm(q) - 1.0) <= 4e-16


def test_matrix_to_quat_covers_each_shepperd_branch():
    """Largest of trace, R11, R22, R33 in turn: small angle and half turns about x, y, z."""
    for k, theta in (((1, 2, 3), 0.3), ((1, 0.1, 0.2), 3.0), ((0.1, 1, -0.2), 3.0), ((0.2, -0.1, 1), 3.0)):
        q_mp = mp_axis_angle_quat(k, theta)
        m = matrix_from_mp_quat(q_mp)
        t = np.trace(m)
        largest = int(np.argmax([t, m[0, 0], m[1, 1], m[2, 2]]))
        assert largest == [(1, 2, 3), (1, 0.1, 0.2), (0.1, 1, -0.2), (0.2, -0.1, 1)].index(k)
        assert quat_error(rot.matrix_to_quat(m), q_mp) <= 1e-15
        assert quat_error(rot.matrix_to_quat(m[None])[0], q_mp) <= 1e-15


def test_matrix_to_quat_half_turn_is_canonical():
    for m, expected in ((np.diag([1.0, -1.0, -1.0]), [1, 0, 0, 0]),
                        (np.diag([-1.0, 1.0, -1.0]), [0, 1, 0, 0]),
                        (np.diag([-1.0, -1.0, 1.0]), [0, 0, 1, 0]),
                        (np.array([[0.0, -1, 0], [-1, 0, 0], [0, 0, -1]]), [-math.sqrt(0.5), math.sqrt(0.5), 0, 0])):
        expected = canonical(np.array(expected, dtype=float))
        np.testing.assert_allclose(rot.matrix_to_quat(m), expected, rtol=0, atol=2e-16)
        np.testing.assert_allclose(rot.matrix_to_quat(m[None])[0], expected, rtol=0, atol=2e-16)


def test_matrix_to_quat_matches_scipy():
    rng = np.random.default_rng(SEED)
    m = rotation_as_matrix(Rotation.from_quat(random_quats(rng, 2000)))
    ref = rotation_from_matrix(m).as_quat()
    ref *= np.where(ref[:, 3] < 0, -1.0, 1.0)[:, None]
    np.testing.assert_allclose(rot.matrix_to_quat(m), ref, rtol=0, atol=2e-15)


@HYPOTHESIS
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=4, max_size=4)
       .filter(lambda c: any(v != 0.0 for v in c)))
def test_property_quaternion_matrix_round_trip(q):
    back = rot.matrix_to_quat(rot.quat_to_matrix(q))
    u = canonical(rot.check_quaternion(q))
    assert min(np.abs(back - u).max(), np.abs(back + u).max()) <= 1e-15
    assert back[3] >= 0.0


# ---------------------------------------------------------------------------
# Round trips and the remaining conversions
# ---------------------------------------------------------------------------

def test_round_trip_quaternion_matrix_quaternion():
    rng = np.random.default_rng(SEED)
    q = np.concatenate([random_quats(rng, 2000), EDGE_QUATS])
    u = rot.check_quaternion(q)
    back = rot.matrix_to_quat(rot.quat_to_matrix(q))
    err = np.minimum(np.abs(back - u).max(axis=1), np.abs(back + u).max(axis=1))
    assert err.max() <= 1e-15
    canon = np.array([canonical(ui) for ui in u])
    clear = np.abs(u[:, 3]) > 1e-12           # the sign of w is defined
    np.testing.assert_allclose(back[clear], canon[clear], rtol=0, atol=1e-15)


def test_round_trip_quaternion_zyx_quaternion_and_matrix():
    rng = np.random.default_rng(SEED)
    q = np.concatenate([random_quats(rng, 2000), EDGE_QUATS])
    angles = rot.quat_to_zyx(q)
    u = rot.check_quaternion(q)
    back = rot.zyx_to_quat(angles)
    err = np.minimum(np.abs(back - u).max(axis=1), np.abs(back + u).max(axis=1))
    assert err.max() <= 1e-15
    np.testing.assert_allclose(rot.matrix_to_zyx(rot.quat_to_matrix(q))[np.abs(angles[:, 1]) < 1.5],
                               angles[np.abs(angles[:, 1]) < 1.5], rtol=0, atol=1e-14)


def test_zyx_to_matrix_and_quat_match_scipy_and_mpmath():
    rng = np.random.default_rng(SEED)
    angles = rng.uniform(-4, 4, size=(500, 3))
    m = rot.zyx_to_matrix(angles)
    np.testing.assert_allclose(m, rotation_as_matrix(Rotation.from_euler("ZYX", angles[:, ::-1])), rtol=0, atol=2e-15)
    for a, mi in zip(angles[:30], m[:30]):
        assert max_abs_diff(mi, mp_zyx_matrix(a)) <= 2e-15
        assert quat_error(rot.zyx_to_quat(a), mp_zyx_quat(*a)) <= 2e-16 * 4
    q = rot.zyx_to_quat(angles)
    assert np.all(q[:, 3] >= 0)
    np.testing.assert_allclose(rot.quat_to_matrix(q), m, rtol=0, atol=2e-15)


def test_zyx_round_trip_inside_the_ranges():
    rng = np.random.default_rng(SEED)
    angles = np.column_stack([rng.uniform(-PI, PI, 1000), rng.uniform(-1.5, 1.5, 1000), rng.uniform(-PI, PI, 1000)])
    np.testing.assert_allclose(rot.quat_to_zyx(rot.zyx_to_quat(angles)), angles, rtol=0, atol=1e-14)
    np.testing.assert_allclose(rot.matrix_to_zyx(rot.zyx_to_matrix(angles)), angles, rtol=0, atol=1e-14)


def test_rotvec_to_quat_and_matrix_match_scipy_and_mpmath():
    rng = np.random.default_rng(SEED)
    v = np.concatenate([rng.normal(size=(500, 3)) * 2,
                        [random_axis(rng) * t for t in TINY_ANGLES + NEAR_PI_ANGLES + [0.0, 7.0]]])
    np.testing.assert_allclose(rot.rotvec_to_matrix(v), rotation_as_matrix(Rotation.from_rotvec(v)), rtol=0, atol=4e-15)
    q = rot.rotvec_to_quat(v)
    assert np.all(q[:, 3] >= 0)
    for vi, qi in zip(v[-20:], q[-20:]):
        theta = MP.sqrt(MP.fsum(MP.mpf(float(c)) ** 2 for c in vi))
        ref = mp_axis_angle_quat(vi, theta) if theta else [0, 0, 0, 1]
        assert quat_error(qi, ref) <= 1e-15


# A half turn (w = 0) with huge components whose rotation vector came out 1.3 ulp longer than pi
# (numpy 1.17's np.linalg.norm rounded it to pi + 2 ulp; today's to pi + 1 ulp).
HALF_TURN_PAST_PI = [6.344776176894596e+16, 1.167499681862437e+16, 9007199254740963.0, 0.0]


def test_rotvec_norm_is_at_most_pi_exactly():
    """|v| <= pi (math.pi, a little below the real pi) for every vector returned, by the exact norm of the
    floats returned, not by one rounding of it: half turns and turns within 1e-15 rad of pi about random
    axes, at every scale, one by one and as a batch."""
    rng = np.random.default_rng(SEED + 9)
    half = np.column_stack([rng.normal(size=(1500, 3)), np.zeros(1500)])
    near = np.column_stack([rng.normal(size=(1500, 3)), rng.uniform(-1e-15, 1e-15, 1500)])
    scales = 10.0 ** rng.integers(-300, 300, size=3000)
    q = np.concatenate([[HALF_TURN_PAST_PI], np.concatenate([half, near]) * scales[:, None]])
    batch = rot.quat_to_rotvec(q)
    for qi, vb in zip(q, batch):
        v = rot.quat_to_rotvec(qi)
        assert mp_norm(v) <= MP.mpf(PI), (qi.tolist(), v.tolist())
        assert mp_norm(vb) <= MP.mpf(PI), (qi.tolist(), vb.tolist())
    # still the right vectors to rounding level (at pi itself, pi k and -pi k are one rotation)
    for i in list(range(50)) + list(range(1501, 1550)):
        ref = mp_rotvec(q[i])
        assert min(max_abs_diff(batch[i], ref), max_abs_diff(-batch[i], ref)) <= 2e-15


# Pythagorean quadruples (a, b, c, d), a^2 + b^2 + c^2 = d^2: the norm of (a, b, c) 2^k is d 2^k exactly.
QUADRUPLES = [(1, 2, 2, 3), (2, 3, 6, 7), (1, 4, 8, 9), (4, 4, 7, 9), (2, 6, 9, 11), (6, 6, 7, 11),
              (3, 4, 12, 13), (2, 5, 14, 15), (2, 10, 11, 15), (1, 12, 12, 17), (8, 9, 12, 17)]


def test_rotvec_to_quat_of_huge_vectors_turns_by_their_norm():
    """Vectors of 1e6 rad and more, also past 1e154 where the squares overflow, turn by their norm found
    to the last bit (here it is exact), one by one and as a batch, on every Python and numpy: 50-digit
    mpmath of sin and cos of |v| / 2 is the reference. One ulp off in |v| would be 1e138 rad or more
    for the overflowing ones, an unrelated quaternion (Python 3.8's math.hypot is such an ulp off for a
    third of them)."""
    rng = np.random.default_rng(SEED + 10)
    v = []
    for k in (21, 60, 200, 500, 512, 531, 600, 700, 900, 1000, 1019):
        for quad in QUADRUPLES:
            signs = rng.choice([-1.0, 1.0], size=3)
            v.append([math.ldexp(float(c), k) for c in rng.permutation(quad[:3]) * signs])
    v = np.array(v)
    with np.errstate(over="ignore"):
        assert np.isinf(np.sum(v * v, axis=1)).sum() == 7 * len(QUADRUPLES)     # past the squares' range
    for got in (rot.rotvec_to_quat(v), np.array([rot.rotvec_to_quat(vi) for vi in v])):
        for vi, qi in zip(v, got):
            assert quat_error(qi, mp_axis_angle_quat(vi, mp_norm(vi))) <= 1e-15, vi.tolist()
            assert qi[3] >= 0.0


def test_rotvec_to_quat_huge_vector_stays_finite():
    rng = np.random.default_rng(SEED)
    v = np.array([random_axis(rng) * t for t in (1e160, 1e200, 1e308)])
    q = rot.rotvec_to_quat(v)
    assert np.all(np.isfinite(q))
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=0, atol=4e-16)
    np.testing.assert_allclose(q, [rot.rotvec_to_quat(vi) for vi in v], rtol=0, atol=1e-15)


def test_rotvec_round_trip_with_relative_accuracy():
    rng = np.random.default_rng(SEED)
    thetas = np.concatenate([TINY_ANGLES, rng.uniform(0, PI - 1e-6, 300)])
    v = np.array([random_axis(rng) * t for t in thetas])
    back = rot.quat_to_rotvec(rot.rotvec_to_quat(v))
    rel = np.linalg.norm(back - v, axis=1) / np.linalg.norm(v, axis=1)
    assert rel.max() <= 1e-12


# ---------------------------------------------------------------------------
# Batch and single paths agree
# ---------------------------------------------------------------------------

def test_batch_equals_per_element_loop():
    rng = np.random.default_rng(SEED)
    q = np.concatenate([random_quats(rng, 200), EDGE_QUATS, random_quats(rng, 3) * 1e-300,
                        random_quats(rng, 3) * 1e300, [[1.0, 0, 0, 0], [0, 0, -1.0, 0]]])
    for function in (rot.check_quaternion, rot.quat_to_matrix, rot.quat_to_zyx, rot.quat_to_rotvec):
        batch = function(q)
        loop = np.array([function(qi) for qi in q])
        assert batch.shape == loop.shape
        if function is rot.quat_to_zyx:
            # x and z alone are ill-conditioned next to gimbal lock: compare the matrices there.
            away = np.abs(loop[:, 1]) < HALF_PI - 1e-6
            np.testing.assert_allclose(batch[away], loop[away], rtol=0, atol=1e-15)
            np.testing.assert_allclose(rot.zyx_to_matrix(batch), rot.zyx_to_matrix(loop), rtol=0, atol=1e-15)
            np.testing.assert_array_equal(batch[:, 1] == HALF_PI, loop[:, 1] == HALF_PI)
        else:
            np.testing.assert_allclose(batch, loop, rtol=0, atol=1e-15)
    m = rot.quat_to_matrix(q)
    for function in (rot.matrix_to_quat, rot.matrix_to_zyx, rot.check_rotation_matrix):
        batch = function(m)
        loop = np.array([function(mi) for mi in m])
        np.testing.assert_allclose(batch, loop, rtol=0, atol=1e-15)
        np.testing.assert_allclose(function(m.reshape(-1, 9)), loop, rtol=0, atol=1e-15)
    angles = rot.quat_to_zyx(q)
    v = rot.quat_to_rotvec(q)
    for function, arg in ((rot.zyx_to_matrix, angles), (rot.zyx_to_quat, angles),
                          (rot.rotvec_to_quat, v), (rot.rotvec_to_matrix, v)):
        batch = function(arg)
        loop = np.array([function(a) for a in arg])
        if batch.shape[-1] == 4:
            # A half turn has w ~ 1e-17 of either sign after rounding: either sign is canonical.
            flip = (np.abs(loop[:, 3]) < 1e-15) & (np.abs(batch + loop).max(axis=1) < 1e-15)
            loop[flip] *= -1
        # numpy's vectorised sin/cos may differ from math's by an ulp.
        np.testing.assert_allclose(batch, loop, rtol=0, atol=4e-15)


def test_batch_shapes_and_single_forms():
    q = (0.1, 0.2, 0.3, 0.9)
    assert rot.quat_to_zyx(q).shape == (3,)
    assert rot.quat_to_zyx([q]).shape == (1, 3)
    assert rot.quat_to_zyx(np.empty((0, 4))).shape == (0, 3)
    assert rot.quat_to_rotvec(np.empty((0, 4))).shape == (0, 3)
    assert rot.quat_to_matrix(np.empty((0, 4))).shape == (0, 3, 3)
    assert rot.matrix_to_quat(np.empty((0, 3, 3))).shape == (0, 4)
    assert rot.zyx_to_matrix(np.empty((0, 3))).shape == (0, 3, 3)
    for form in (q, list(q), np.array(q), np.array([1, 2, 3, 9])):
        np.testing.assert_allclose(rot.quat_to_zyx(form), rot.quat_to_zyx(np.array(form, dtype=float)[None])[0],
                                   rtol=0, atol=1e-15)
    m = rot.quat_to_matrix(q)
    for form in (m, m.ravel(), tuple(m.ravel()), m.tolist()):
        np.testing.assert_allclose(rot.matrix_to_quat(form), rot.matrix_to_quat(m[None])[0], rtol=0, atol=1e-15)

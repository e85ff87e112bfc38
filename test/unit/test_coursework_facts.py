"""The coursework's facts about rotations (sections 1-3), checked numerically.

Where the coursework report is wrong the test checks the corrected statement
(see the errata next to the report): orthogonality gives det = +-1 and a
rotation is the det = +1 case; the *columns* of aR_b are b's axes in a;
Y-Z-Y locks at beta = 0 or pi, X-Y-Z and Z-Y-X at beta = +-90 deg; a half turn
does not commute with every rotation about another axis.
"""
import math

import numpy as np
import pytest
from scipy_ref import Rotation, rotation_as_matrix

from cw1 import rotations as rot

SEED = 1108
PI = math.pi


def Rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def skew(k):
    return np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])


def rodrigues(k, theta):
    """R(k, theta) = I + sin(theta) K + (1 - cos(theta)) K^2 (section 1b)."""
    K = skew(k)
    return np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * (K @ K)


def random_axis(rng):
    k = rng.normal(size=3)
    return k / np.linalg.norm(k)


def random_rotations(rng, n):
    return rotation_as_matrix(Rotation.from_quat(rng.normal(size=(n, 4))))


# ---------------------------------------------------------------------------
# Section 1
# ---------------------------------------------------------------------------

def test_rotation_matrix_has_det_plus_one_and_entries_at_most_one():
    rng = np.random.default_rng(SEED)
    m = rot.quat_to_matrix(rng.normal(size=(2000, 4)))
    np.testing.assert_allclose(np.linalg.det(m), 1.0, rtol=0, atol=1e-14)
    assert np.abs(m).max() <= 1.0 + 1e-15
    # every column (and row) has unit norm, which is what bounds each entry
    np.testing.assert_allclose(np.linalg.norm(m, axis=1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(m, axis=2), 1.0, rtol=0, atol=1e-15)


def test_orthogonality_alone_allows_det_minus_one_which_is_not_a_rotation():
    rng = np.random.default_rng(SEED)
    reflection = random_rotations(rng, 1)[0] @ np.diag([1.0, 1.0, -1.0])
    np.testing.assert_allclose(reflection.T @ reflection, np.eye(3), rtol=0, atol=1e-15)
    assert np.linalg.det(reflection) == pytest.approx(-1.0, abs=1e-14)
    with pytest.raises(ValueError, match="reflection"):
        rot.check_rotation_matrix(reflection)


def test_rodrigues_negated_axis_and_angle_give_the_same_matrix():
    rng = np.random.default_rng(SEED)
    for _ in range(200):
        k = random_axis(rng)
        theta = rng.uniform(-2 * PI, 2 * PI)
        np.testing.assert_allclose(rodrigues(-k, -theta), rodrigues(k, theta), rtol=0, atol=1e-15)
        # and the formula is the rotation the library and scipy compute
        np.testing.assert_allclose(rodrigues(k, theta), rot.rotvec_to_matrix(theta * k), rtol=0, atol=4e-15)
        np.testing.assert_allclose(rodrigues(k, theta), rotation_as_matrix(Rotation.from_rotvec(theta * k)),
                                   rtol=0, atol=4e-15)
    # the negated axis alone (or the negated angle alone) is the inverse rotation, not the same one
    k, theta = np.array([0.0, 0.6, 0.8]), 0.7
    assert np.abs(rodrigues(-k, theta) - rodrigues(k, theta)).max() > 0.5
    np.testing.assert_allclose(rodrigues(-k, theta), rodrigues(k, theta).T, rtol=0, atol=1e-15)


def test_columns_are_the_axes_of_frame_b_in_frame_a():
    # Frame b: frame a turned 90 deg about z.  Its axes, written in a, are known
    # without any matrix: x_b = y_a, y_b = -x_a, z_b = z_a.
    aRb = rot.quat_to_matrix((0.0, 0.0, math.sin(PI / 4), math.cos(PI / 4)))
    x_b, y_b, z_b = np.array([0.0, 1.0, 0.0]), np.array([-1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(aRb[:, 0], x_b, rtol=0, atol=1e-15)
    np.testing.assert_allclose(aRb[:, 1], y_b, rtol=0, atol=1e-15)
    np.testing.assert_allclose(aRb[:, 2], z_b, rtol=0, atol=1e-15)
    # the rows are not b's axes (the report's claim) ...
    assert np.abs(aRb[0] - x_b).max() > 1.0
    # ... they are a's axes written in b: x_a = -y_b, y_a = x_b
    np.testing.assert_allclose(aRb[0], [0.0, -1.0, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(aRb[1], [1.0, 0.0, 0.0], rtol=0, atol=1e-15)


def test_columns_map_frame_b_coordinates_to_frame_a():
    rng = np.random.default_rng(SEED)
    for q in rng.normal(size=(50, 4)):
        aRb = rot.quat_to_matrix(q)
        r = Rotation.from_quat(q)
        for i, e in enumerate(np.eye(3)):
            # the i-th axis of b, rotated into a, is the i-th column
            np.testing.assert_allclose(r.apply(e), aRb[:, i], rtol=0, atol=2e-15)
        p_b = rng.normal(size=3)
        np.testing.assert_allclose(aRb @ p_b, sum(p_b[i] * aRb[:, i] for i in range(3)), rtol=0, atol=1e-14)


def test_axis_is_the_eigenvector_of_eigenvalue_one():
    rng = np.random.default_rng(SEED)
    for _ in range(100):
        k = random_axis(rng)
        theta = rng.uniform(0.05, PI)
        m = rot.rotvec_to_matrix(theta * k)
        np.testing.assert_allclose(m @ k, k, rtol=0, atol=1e-14)
        values, vectors = np.linalg.eig(m)
        i = np.argmin(np.abs(values - 1.0))
        assert abs(values[i] - 1.0) < 1e-12
        v = np.real(vectors[:, i])
        v /= np.linalg.norm(v)
        assert abs(abs(v @ k) - 1.0) < 1e-10


def test_other_eigenvalues_are_exp_plus_minus_i_theta():
    rng = np.random.default_rng(SEED)
    for theta in list(rng.uniform(0.05, PI - 0.05, 100)) + [PI / 2, PI]:
        m = rot.rotvec_to_matrix(theta * random_axis(rng))
        values = np.linalg.eigvals(m)
        expected = np.array([1.0, np.exp(1j * theta), np.exp(-1j * theta)])
        # match each expected eigenvalue to a computed one
        for e in expected:
            assert np.abs(values - e).min() < 1e-7
        # Re(lambda) = cos(theta) for the complex pair, so trace = 1 + 2 cos(theta)
        assert np.trace(m) == pytest.approx(1.0 + 2.0 * math.cos(theta), abs=1e-14)


# ---------------------------------------------------------------------------
# Section 2: gimbal lock
# ---------------------------------------------------------------------------

def yzy(a, b, c):
    return Ry(a) @ Rz(b) @ Ry(c)


def xyz(a, b, c):
    return Rx(a) @ Ry(b) @ Rz(c)


def zyx(a, b, c):
    """Z-Y-X with the middle angle b: Rz(a) Ry(b) Rx(c), via the library (its order is x, y, z)."""
    return rot.zyx_to_matrix((c, b, a))


def angular_velocity_jacobian(euler, angles, h=1e-6):
    """3x3 matrix whose columns are the angular velocities per unit rate of each angle."""
    r = euler(*angles)
    cols = []
    for i in range(3):
        d = np.zeros(3)
        d[i] = h
        dr = (euler(*(angles + d)) - euler(*(angles - d))) / (2 * h)
        w = dr @ r.T                     # skew-symmetric: [omega]x
        cols.append([w[2, 1], w[0, 2], w[1, 0]])
    return np.array(cols).T


@pytest.mark.parametrize("beta", [0.0, PI, 1e-7, -1e-7, PI - 1e-7, 0.3, PI / 2, -PI / 2, PI / 2 + 1e-7])
def test_yzy_jacobian_determinant_is_sin_beta(beta):
    """|det J| = |sin beta|: Y-Z-Y loses a degree of freedom at beta = 0 and pi only."""
    rng = np.random.default_rng(SEED)
    a, c = rng.uniform(-PI, PI, 2)
    j = angular_velocity_jacobian(yzy, np.array([a, beta, c]))
    assert abs(np.linalg.det(j)) == pytest.approx(abs(math.sin(beta)), abs=1e-8)


@pytest.mark.parametrize("euler", [xyz, zyx], ids=["xyz", "zyx"])
@pytest.mark.parametrize("beta", [PI / 2, -PI / 2, PI / 2 - 1e-7, -PI / 2 + 1e-7, 0.0, PI, 0.3, 1e-7])
def test_xyz_and_zyx_jacobian_determinant_is_cos_beta(euler, beta):
    """|det J| = |cos beta|: X-Y-Z and Z-Y-X lose a degree of freedom at beta = +-90 deg."""
    rng = np.random.default_rng(SEED)
    a, c = rng.uniform(-PI, PI, 2)
    j = angular_velocity_jacobian(euler, np.array([a, beta, c]))
    assert abs(np.linalg.det(j)) == pytest.approx(abs(math.cos(beta)), abs=1e-8)


def test_yzy_locks_at_beta_0_and_pi_not_at_90_degrees():
    rng = np.random.default_rng(SEED)
    for _ in range(20):
        a, c, d = rng.uniform(-PI, PI, 3)
        # beta = 0: only a + c matters; beta = pi: only a - c matters
        np.testing.assert_allclose(yzy(a + d, 0.0, c - d), yzy(a, 0.0, c), rtol=0, atol=1e-14)
        np.testing.assert_allclose(yzy(a + d, PI, c + d), yzy(a, PI, c), rtol=0, atol=1e-14)
        # beta = 90 deg: the same change of the outer angles gives another rotation
        if abs(math.sin(d)) > 0.1:
            assert np.abs(yzy(a + d, PI / 2, c - d) - yzy(a, PI / 2, c)).max() > 0.05
            assert np.abs(yzy(a + d, PI / 2, c + d) - yzy(a, PI / 2, c)).max() > 0.05
        sv = np.linalg.svd(angular_velocity_jacobian(yzy, np.array([a, PI / 2, c])), compute_uv=False)
        assert sv.min() > 0.5
        sv = np.linalg.svd(angular_velocity_jacobian(yzy, np.array([a, 0.0, c])), compute_uv=False)
        assert sv.min() < 1e-8


def test_xyz_and_zyx_lock_at_plus_minus_90_degrees():
    rng = np.random.default_rng(SEED)
    for _ in range(20):
        a, c, d = rng.uniform(-PI, PI, 3)
        # X-Y-Z at beta = +90 deg: only a + c matters; at -90 deg only a - c
        np.testing.assert_allclose(xyz(a + d, PI / 2, c - d), xyz(a, PI / 2, c), rtol=0, atol=1e-14)
        np.testing.assert_allclose(xyz(a + d, -PI / 2, c + d), xyz(a, -PI / 2, c), rtol=0, atol=1e-14)
        # Z-Y-X at beta = +90 deg: only a - c matters; at -90 deg only a + c
        np.testing.assert_allclose(zyx(a + d, PI / 2, c + d), zyx(a, PI / 2, c), rtol=0, atol=1e-14)
        np.testing.assert_allclose(zyx(a + d, -PI / 2, c - d), zyx(a, -PI / 2, c), rtol=0, atol=1e-14)
        if abs(math.sin(d)) > 0.1:
            assert np.abs(xyz(a + d, 0.0, c - d) - xyz(a, 0.0, c)).max() > 0.05
            assert np.abs(zyx(a + d, 0.0, c + d) - zyx(a, 0.0, c)).max() > 0.05
        for euler in (xyz, zyx):
            sv = np.linalg.svd(angular_velocity_jacobian(euler, np.array([a, PI / 2, c])), compute_uv=False)
            assert sv.min() < 1e-8
            sv = np.linalg.svd(angular_velocity_jacobian(euler, np.array([a, 0.0, c])), compute_uv=False)
            assert sv.min() > 0.5


def test_report_quaternion_matrix_formula_is_the_rotation_of_q():
    """Section 2b's matrix, written for q = (w, x, y, z), matches scipy and the library (x, y, z, w)."""
    rng = np.random.default_rng(SEED)
    for q in rng.normal(size=(200, 4)):
        x, y, z, w = q / np.linalg.norm(q)
        m = np.array([[1 - 2 * y * y - 2 * z * z, 2 * x * y - 2 * w * z, 2 * x * z + 2 * w * y],
                      [2 * x * y + 2 * w * z, 1 - 2 * x * x - 2 * z * z, 2 * y * z - 2 * w * x],
                      [2 * x * z - 2 * w * y, 2 * y * z + 2 * w * x, 1 - 2 * x * x - 2 * y * y]])
        np.testing.assert_allclose(m, rotation_as_matrix(Rotation.from_quat(q)), rtol=0, atol=2e-15)
        np.testing.assert_allclose(m, rot.quat_to_matrix(q), rtol=0, atol=2e-15)


# ---------------------------------------------------------------------------
# Section 3
# ---------------------------------------------------------------------------

def test_q_and_minus_q_give_the_same_matrix():
    rng = np.random.default_rng(SEED)
    for q in rng.normal(size=(500, 4)):
        np.testing.assert_allclose(rot.quat_to_matrix(-q), rot.quat_to_matrix(q), rtol=0, atol=0)
        np.testing.assert_allclose(rotation_as_matrix(Rotation.from_quat(-q)), rotation_as_matrix(Rotation.from_quat(q)),
                                   rtol=0, atol=1e-15)
    # negating only the vector part (the inverse rotation) does change the matrix
    q = np.array([0.1, 0.2, 0.3, 0.9])
    assert np.abs(rot.quat_to_matrix(q) - rot.quat_to_matrix(q * [-1, -1, -1, 1])).max() > 0.1


def commute(a, b):
    return np.abs(a @ b - b @ a).max()


def test_rotations_about_the_same_axis_commute():
    rng = np.random.default_rng(SEED)
    for _ in range(100):
        k = random_axis(rng)
        a, b = rng.uniform(-PI, PI, 2)
        ra, rb = rodrigues(k, a), rodrigues(k, b)
        assert commute(ra, rb) < 1e-14
        np.testing.assert_allclose(ra @ rb, rodrigues(k, a + b), rtol=0, atol=1e-14)
    assert commute(Rz(0.7), Rz(-2.1)) < 1e-15


def test_identity_commutes_with_every_rotation():
    rng = np.random.default_rng(SEED)
    for m in random_rotations(rng, 100):
        assert commute(np.eye(3), m) == 0.0
        assert commute(rodrigues(random_axis(rng), 0.0), m) < 1e-15


def test_half_turns_about_perpendicular_axes_commute():
    rng = np.random.default_rng(SEED)
    assert commute(Rx(PI), Ry(PI)) < 1e-15
    for _ in range(100):
        k1 = random_axis(rng)
        k2 = np.cross(k1, random_axis(rng))
        k2 /= np.linalg.norm(k2)
        a, b = rodrigues(k1, PI), rodrigues(k2, PI)
        assert commute(a, b) < 1e-14
        # their product is the half turn about the third perpendicular axis
        np.testing.assert_allclose(a @ b, rodrigues(np.cross(k1, k2), PI), rtol=0, atol=1e-14)


def test_half_turn_about_x_does_not_commute_with_a_rotation_about_y():
    """The report claims Rx(180 deg) commutes with any Ry: false."""
    a, b = Rx(PI) @ Ry(0.4), Ry(0.4) @ Rx(PI)
    # Rx(pi) Ry(t) Rx(pi)^-1 = Ry(-t), so the products differ by Rx(pi)(Ry(t) - Ry(-t)): entries +-2 sin t
    assert commute(Rx(PI), Ry(0.4)) == pytest.approx(2 * math.sin(0.4), abs=1e-15)
    assert np.abs(a - b).max() > 0.7
    np.testing.assert_allclose(Rx(PI) @ Ry(0.4) @ Rx(PI).T, Ry(-0.4), rtol=0, atol=1e-15)


def test_half_turns_about_non_perpendicular_axes_do_not_commute():
    k = np.array([math.cos(1.0), math.sin(1.0), 0.0])
    assert commute(Rx(PI), rodrigues(k, PI)) > 0.5
    # nor does a half turn with a generic rotation
    rng = np.random.default_rng(SEED)
    for m in random_rotations(rng, 20):
        assert commute(Rx(PI), m) > 1e-3

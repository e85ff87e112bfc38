"""Tests of the scipy reference helper (test/unit/scipy_ref.py) against hand-written rotations.

They run on every scipy the tests run on (1.3 on Noetic's Python, today's on Debian), so they show
that both branches of each helper give the same meaning: R = Rz(theta) for a turn about z, the
quaternion of a given matrix, the angle of a rotation in [0, pi].
"""
import math
import os
import re

import numpy as np
import pytest

from scipy_ref import Rotation, rotation_as_matrix, rotation_from_matrix, rotation_magnitude


def rz(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("theta", [0.0, 0.3, -1.2, math.pi / 2, math.pi])
def test_matrix_of_a_turn_about_z(theta):
    r = Rotation.from_rotvec([0.0, 0.0, theta])
    np.testing.assert_allclose(rotation_as_matrix(r), rz(theta), rtol=0, atol=1e-15)
    assert rotation_magnitude(r) == pytest.approx(abs(theta), abs=1e-15)


def test_batches_keep_their_shape():
    thetas = np.array([0.1, 2.0, -3.0])
    r = Rotation.from_rotvec(np.outer(thetas, [0.0, 0.0, 1.0]))
    m = rotation_as_matrix(r)
    assert m.shape == (3, 3, 3)
    for mi, t in zip(m, thetas):
        np.testing.assert_allclose(mi, rz(t), rtol=0, atol=1e-15)
    mag = rotation_magnitude(r)
    assert mag.shape == (3,)
    np.testing.assert_allclose(mag, np.abs(thetas), rtol=0, atol=1e-15)
    q = rotation_from_matrix(m).as_quat()
    expected = np.array([[0.0, 0.0, math.sin(t / 2), math.cos(t / 2)] for t in thetas])
    q *= np.sign(np.sum(q * expected, axis=1))[:, None]          # q and -q are one rotation
    np.testing.assert_allclose(q, expected, rtol=0, atol=1e-15)


def test_quaternion_of_a_matrix():
    # 90 degrees about x: y -> z, z -> -y; q = (sin 45°, 0, 0, cos 45°)
    m = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    q = rotation_from_matrix(m).as_quat()
    h = math.sqrt(0.5)
    assert min(np.abs(q - [h, 0, 0, h]).max(), np.abs(q + [h, 0, 0, h]).max()) < 1e-15
    assert isinstance(rotation_magnitude(rotation_from_matrix(m)), float)
    assert rotation_magnitude(rotation_from_matrix(m)) == pytest.approx(math.pi / 2, abs=1e-15)


def test_magnitude_of_a_negative_w_quaternion_is_at_most_pi():
    # q and -q are one rotation: 2 atan2(|v|, |w|), not 2 atan2(|v|, w)
    q = [0.0, 0.0, math.sin(0.2), -math.cos(0.2)]
    assert rotation_magnitude(Rotation.from_quat(q)) == pytest.approx(0.4, abs=1e-15)


def test_every_unit_test_takes_scipy_rotation_from_here():
    """No test in test/unit imports scipy's Rotation itself or calls what scipy 1.3 lacks (or has
    under another name): a new one would fail only on Noetic's scipy (make test-noetic)."""
    here = os.path.dirname(os.path.abspath(__file__))
    own = os.path.basename(__file__)
    banned = re.compile(r"scipy\.spatial\.transform|Rotation\.from_(?:matrix|dcm)\(|\.as_(?:matrix|dcm)\(\)"
                        r"|\.magnitude\(\)")
    found = []
    for name in sorted(os.listdir(here)):
        if name.endswith(".py") and name not in ("scipy_ref.py", own):
            with open(os.path.join(here, name), encoding="utf-8") as fh:
                for number, line in enumerate(fh, 1):
                    if banned.search(line):
                        found.append("%s:%d: %s" % (name, number, line.strip()))
    assert found == [], "use scipy_ref (Rotation, rotation_as_matrix, rotation_from_matrix, rotation_magnitude):\n" \
        + "\n".join(found)

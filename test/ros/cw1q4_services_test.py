#!/usr/bin/python3
"""rostest: the rotation_converter services against scipy, good and bad input."""
import subprocess
import unittest

import numpy as np
import rospy
import rostest
import yaml
from geometry_msgs.msg import Quaternion
from scipy.spatial.transform import Rotation
from std_msgs.msg import Float64MultiArray

from cw1.srv import quat2rodrigues, quat2zyx, rotmat2quat

PKG = "cw1"
SERVICES = {"quat2zyx": quat2zyx, "quat2rodrigues": quat2rodrigues, "rotmat2quat": rotmat2quat}


def zyx_matrix(x, y, z):
    """R = Rz(z) Ry(y) Rx(x), built from scipy's elementary rotations."""
    return (Rotation.from_euler("z", z) * Rotation.from_euler("y", y)
            * Rotation.from_euler("x", x)).as_matrix()


class RotationServicesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("cw1q4_services_test")
        cls.rng = np.random.default_rng(rospy.get_param("~seed"))
        cls.n_random = rospy.get_param("~random_cases")
        cls.proxies = {}
        for name, srv in SERVICES.items():
            rospy.wait_for_service(name, timeout=30.0)
            cls.proxies[name] = rospy.ServiceProxy(name, srv, persistent=True)

    def random_quaternions(self):
        q = self.rng.normal(size=(self.n_random, 4))
        # arbitrary scale: the service normalises
        return q * 10.0 ** self.rng.uniform(-3, 3, size=(self.n_random, 1))

    def assert_still_serving(self):
        """After a rejected request every service still answers a valid one."""
        self.assertAlmostEqual(self.proxies["quat2zyx"](Quaternion(0, 0, 0, 1)).y.data, 0.0)
        self.assertAlmostEqual(self.proxies["quat2rodrigues"](Quaternion(0, 0, 0, 2)).z.data, 0.0)
        w = self.proxies["rotmat2quat"](Float64MultiArray(data=list(np.eye(3).ravel()))).q.w
        self.assertAlmostEqual(w, 1.0)

    def test_quat2zyx_matches_scipy(self):
        for q in self.random_quaternions():
            res = self.proxies["quat2zyx"](Quaternion(*q))
            x, y, z = res.x.data, res.y.data, res.z.data
            self.assertTrue(-np.pi <= x <= np.pi and -np.pi <= z <= np.pi)
            self.assertTrue(-np.pi / 2 <= y <= np.pi / 2)
            np.testing.assert_allclose(zyx_matrix(x, y, z), Rotation.from_quat(q).as_matrix(),
                                       rtol=0, atol=1e-14)
            # away from gimbal lock the angles themselves are unique
            if abs(y) < 1.5:
                zr, yr, xr = Rotation.from_quat(q).as_euler("ZYX")
                np.testing.assert_allclose([x, y, z], [xr, yr, zr], rtol=0, atol=1e-12)

    def test_quat2zyx_gimbal_lock(self):
        for pitch in (np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-7, -np.pi / 2 + 1e-7, np.pi / 2 - 1e-12):
            q = Rotation.from_euler("ZYX", [0.3, pitch, -0.2]).as_quat()
            res = self.proxies["quat2zyx"](Quaternion(*q))
            np.testing.assert_allclose(zyx_matrix(res.x.data, res.y.data, res.z.data),
                                       Rotation.from_quat(q).as_matrix(), rtol=0, atol=1e-14)
            self.assertAlmostEqual(res.y.data, pitch, delta=1e-7)

    def test_quat2rodrigues_matches_scipy(self):
        for q in self.random_quaternions():
            res = self.proxies["quat2rodrigues"](Quaternion(*q))
            v = np.array([res.x.data, res.y.data, res.z.data])
            ref = Rotation.from_quat(q).as_rotvec()  # scipy: angle in [0, pi]
            self.assertLessEqual(np.linalg.norm(v), np.pi + 1e-12)
            np.testing.assert_allclose(v, ref, rtol=1e-9, atol=1e-12)
            # q and -q are the same rotation and give the same vector
            neg = self.proxies["quat2rodrigues"](Quaternion(*(-q)))
            np.testing.assert_allclose([neg.x.data, neg.y.data, neg.z.data], v, rtol=0, atol=1e-15)

    def test_quat2rodrigues_tiny_angle(self):
        for angle in (1e-15, 1e-10, 1e-7):
            axis = np.array([0.48, -0.6, 0.64])
            q = np.r_[axis * np.sin(angle / 2), np.cos(angle / 2)]
            res = self.proxies["quat2rodrigues"](Quaternion(*q))
            np.testing.assert_allclose([res.x.data, res.y.data, res.z.data], angle * axis, rtol=1e-9, atol=0)

    def test_rotmat2quat_matches_scipy(self):
        for q in self.random_quaternions():
            R = Rotation.from_quat(q).as_matrix()
            res = self.proxies["rotmat2quat"](Float64MultiArray(data=list(R.ravel())))
            got = np.array([res.q.x, res.q.y, res.q.z, res.q.w])
            ref = Rotation.from_matrix(R).as_quat()
            ref = ref if ref[3] >= 0 else -ref
            self.assertGreaterEqual(got[3], 0.0)
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)

    def test_bad_quaternions_are_rejected_and_node_lives_on(self):
        # (quaternion, the reason the answer must give)
        bad = [((0, 0, 0, 0), "quaternion has zero norm"),
               ((np.nan, 0, 0, 1), "quaternion has non-finite components"),
               ((0, np.inf, 0, 1), "quaternion has non-finite components"),
               ((0, 0, -np.inf, 1), "quaternion has non-finite components")]
        for service in ("quat2zyx", "quat2rodrigues"):
            for q, reason in bad:
                with self.subTest(service=service, q=q):
                    with self.assertRaisesRegex(rospy.ServiceException, reason):
                        self.proxies[service](Quaternion(*q))
                    self.assert_still_serving()

    def test_bad_matrices_are_rejected_and_node_lives_on(self):
        reflection = np.diag([1.0, 1.0, -1.0])
        sheared = np.eye(3)
        sheared[0, 1] = 1e-3
        # reason the answer must give -> request data
        bad = {
            r"expected 9 numbers, got 8": [1.0] * 8,
            r"expected 9 numbers, got 10": [0.0] * 10,
            r"non-finite": [np.nan] + [0.0] * 8,
            r"not orthonormal \(max \|R\^T R - I\| = 1\.0e-03 > 1e-06\)": list(sheared.ravel()),
            r"is a reflection \(det = -1\)": list(reflection.ravel()),
        }
        for reason, data in bad.items():
            with self.subTest(reason=reason):
                with self.assertRaisesRegex(rospy.ServiceException, reason):
                    self.proxies["rotmat2quat"](Float64MultiArray(data=data))
                self.assert_still_serving()
        # within the 1e-6 tolerance is accepted
        near = np.eye(3)
        near[0, 1] = 1e-8
        w = self.proxies["rotmat2quat"](Float64MultiArray(data=list(near.ravel()))).q.w
        self.assertAlmostEqual(w, 1.0, places=7)

    def test_rosservice_command_line(self):
        """The service answers the rosservice tool: 90 deg about z -> z = pi/2."""
        out = subprocess.run(
            ["rosservice", "call", rospy.resolve_name("quat2zyx"),
             "{q: {x: 0.0, y: 0.0, z: 0.7071067811865476, w: 0.7071067811865476}}"],
            capture_output=True, text=True, encoding="utf-8", errors="replace", timeout=60,
            check=True).stdout
        # rosservice prints the response as YAML: {x: {data: ...}, y: ..., z: ...}
        values = {key: field["data"] for key, field in yaml.safe_load(out).items()}
        self.assertEqual(set(values), {"x", "y", "z"}, out)
        self.assertAlmostEqual(values["z"], np.pi / 2, places=12)
        self.assertAlmostEqual(values["x"], 0.0, places=12)
        self.assertAlmostEqual(values["y"], 0.0, places=12)


if __name__ == "__main__":
    rostest.rosrun(PKG, "cw1q4_services", RotationServicesTest)

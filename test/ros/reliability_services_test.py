#!/usr/bin/python3
"""rostest: the rotation services under concurrent load and hostile requests.

`~clients` threads (8), each with its own persistent proxies, make `~calls_per_client` calls
(5,000) drawn from a seeded mix of valid and invalid requests:

* valid quaternions of any scale (1e-3..1e3), with +-0 components, with subnormal components next
  to normal ones, made only of subnormals (down to 5e-324 = 2^-1074), or of size 1e300 (their
  squares overflow): every answer must be finite and equal scipy's on the exactly rescaled input;
* invalid quaternions: zero (also -0.0 everywhere), NaN, +-inf (also next to subnormals);
* valid matrices: random rotations, half turns and identities written with -0.0 entries, the
  identity with subnormal perturbations;
* invalid matrices: wrong length (0, 1, 8, 10, 81), NaN/inf entries, not orthonormal (sheared,
  scaled, zero, made of subnormals), reflections (det = -1).

Every invalid request must come back as the handler's own rospy.ServiceException (rospy reports
it as "service cannot process request: <text>", where the text names the input, "quaternion" or
"rotation matrix", and the expected reason), never as an unhandled error ("error processing
request"), and the node must
not die (its PID is read over XML-RPC before and after: respawn would hide a crash).  A call that
takes longer than `~call_timeout` seconds counts as a hang.  The totals are printed.
"""
import sys
import threading
import time
import traceback
import unittest
from collections import Counter
import xmlrpc.client

import numpy as np
import rosgraph
import rospy
import rostest
from geometry_msgs.msg import Quaternion
from scipy.spatial.transform import Rotation
from std_msgs.msg import Float64MultiArray

from cw1.srv import quat2rodrigues, quat2zyx, rotmat2quat

PKG = "cw1"
NODE = "rotation_converter"      # in this test's namespace (the launch's)
SERVICES = {"quat2zyx": quat2zyx, "quat2rodrigues": quat2rodrigues, "rotmat2quat": rotmat2quat}
TINY = 5e-324                     # 2**-1074, the smallest subnormal
TWO_537 = 2.0 ** 537              # TINY * TWO_537 * TWO_537 == 1.0 exactly
REJECTED = "service cannot process request: "


def node_pid(name):
    uri = rosgraph.Master(rospy.get_name()).lookupNode(rospy.resolve_name(name))
    code, _, pid = xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())
    if code != 1:
        raise RuntimeError(f"getPid of {name} failed")
    return pid


def exact_rescale(q):
    """q scaled by a power of two (exact) so that its largest |component| is in [1, 2)."""
    m = float(np.max(np.abs(q)))
    _, e = np.frexp(m)
    e = int(e) - 1
    out = np.asarray(q, dtype=float)
    # two steps so that neither the factor nor the intermediate result leaves the float range
    for part in (-(e // 2), -(e - e // 2)):
        out = out * 2.0 ** part
    return out


def zyx_matrix(x, y, z):
    return (Rotation.from_euler("z", z) * Rotation.from_euler("y", y)
            * Rotation.from_euler("x", x)).as_matrix()


# --------------------------------------------------------------------------- request generators
# Each returns (service, payload, expectation); expectation is ("ok", reference) or
# ("reject", reason regex).

def _quat_service(rng):
    return "quat2zyx" if rng.random() < 0.5 else "quat2rodrigues"


def valid_quaternion(rng):
    kind = rng.integers(6)
    if kind == 0:                                   # any scale
        q = rng.normal(size=4) * 10.0 ** rng.uniform(-3, 3)
        label = "random"
    elif kind == 1:                                 # signed zeros around a unit axis
        q = np.array([-0.0, 0.0, -0.0, 0.0])
        q[rng.integers(4)] = rng.choice([-1.0, 1.0])
        label = "axis with signed zeros"
    elif kind == 2:                                 # subnormals next to normal numbers
        q = rng.normal(size=4)
        q[rng.integers(4)] = rng.choice([TINY, -TINY, 1e-310, -2.5e-320])
        label = "subnormal component"
    elif kind == 3:                                 # only subnormals
        q = rng.integers(-3, 4, size=4).astype(float) * TINY
        if not q.any():
            q[rng.integers(4)] = TINY
        if rng.random() < 0.5:
            q = q * float(rng.integers(1, 2 ** 20))     # larger subnormals, still exact
        label = "only subnormals"
    elif kind == 4:                                 # squares overflow
        q = rng.normal(size=4) * 1e300
        label = "1e300 scale"
    else:                                           # a single subnormal and zeros
        q = np.array([0.0, -0.0, 0.0, -0.0])
        q[rng.integers(4)] = rng.choice([TINY, -TINY])
        label = "one subnormal"
    return _quat_service(rng), tuple(float(v) for v in q), ("ok", label)


def invalid_quaternion(rng):
    kind = rng.integers(4)
    if kind == 0:
        q = [0.0, 0.0, 0.0, 0.0]
        return _quat_service(rng), tuple(q), ("reject", "zero norm")
    if kind == 1:
        q = [-0.0, 0.0, -0.0, -0.0]
        return _quat_service(rng), tuple(q), ("reject", "zero norm")
    q = list(rng.normal(size=4)) if kind == 2 else [TINY, 0.0, -TINY, 0.0]
    q[rng.integers(4)] = float(rng.choice([np.nan, np.inf, -np.inf]))
    return _quat_service(rng), tuple(float(v) for v in q), ("reject", "non-finite")


def _signed_zero_matrix(rng, m):
    m = np.array(m, dtype=float)
    m[m == 0.0] = rng.choice([-0.0, 0.0], size=int((m == 0.0).sum()))
    return m


def valid_matrix(rng):
    kind = rng.integers(4)
    if kind == 0:
        R = Rotation.random(random_state=int(rng.integers(2 ** 31))).as_matrix()
        label = "random"
    elif kind == 1:                                 # half turns about an axis, -0.0 entries
        R = _signed_zero_matrix(rng, np.diag(np.roll([1.0, -1.0, -1.0], rng.integers(3))))
        label = "half turn"
    elif kind == 2:
        R = _signed_zero_matrix(rng, np.eye(3))
        label = "identity with signed zeros"
    else:
        R = np.eye(3)
        i, j = rng.integers(3, size=2)
        R[i, j] += float(rng.choice([TINY, -TINY, 1e-310]))
        label = "identity with subnormals"
    return "rotmat2quat", [float(v) for v in R.ravel()], ("ok", label)


def invalid_matrix(rng):
    kind = rng.integers(5)
    if kind == 0:
        n = int(rng.choice([0, 1, 8, 10, 81]))
        return "rotmat2quat", [0.5] * n, ("reject", f"expected 9 numbers, got {n}")
    if kind == 1:
        R = Rotation.random(random_state=int(rng.integers(2 ** 31))).as_matrix().ravel()
        R[rng.integers(9)] = float(rng.choice([np.nan, np.inf, -np.inf]))
        return "rotmat2quat", list(R), ("reject", "non-finite")
    if kind == 2:
        choices = (lambda: np.eye(3) + np.triu(np.full((3, 3), 1e-3), 1),   # sheared
                   lambda: 2.0 * np.eye(3),                                # scaled
                   lambda: np.zeros((3, 3)),                               # zero
                   lambda: np.full((3, 3), TINY),                          # only subnormals
                   lambda: np.eye(3) * (1.0 + 1e-5))                       # beyond 1e-6
        R = choices[rng.integers(len(choices))]()
        return "rotmat2quat", list(R.ravel()), ("reject", "not orthonormal")
    R = Rotation.random(random_state=int(rng.integers(2 ** 31))).as_matrix()
    R = -R if kind == 3 else R @ np.diag([1.0, 1.0, -1.0])
    return "rotmat2quat", list(R.ravel()), ("reject", "reflection")


GENERATORS = (valid_quaternion, invalid_quaternion, valid_matrix, invalid_matrix)


# --------------------------------------------------------------------------- checks

def check_answer(service, payload, response):
    """None if the response is right, else a description of what is wrong."""
    if service == "rotmat2quat":
        q = np.array([response.q.x, response.q.y, response.q.z, response.q.w])
        if not np.isfinite(q).all():
            return f"non-finite quaternion {q}"
        R = np.array(payload).reshape(3, 3)
        if abs(np.linalg.norm(q) - 1.0) > 1e-12 or q[3] < 0.0:
            return f"not a canonical unit quaternion: {q}"
        got = Rotation.from_quat(q).as_matrix()
        if not np.allclose(got, R, rtol=0, atol=1e-12):
            return f"quaternion {q} is not the rotation {R.tolist()}"
        ref = Rotation.from_matrix(R).as_quat()
        ref = ref if ref[3] >= 0 else -ref
        if q[3] > 1e-6 and not np.allclose(q, ref, rtol=0, atol=1e-12):
            return f"quaternion {q} differs from scipy {ref}"
        return None
    v = np.array([response.x.data, response.y.data, response.z.data])
    if not np.isfinite(v).all():
        return f"non-finite answer {v}"
    q = exact_rescale(payload)
    expected = Rotation.from_quat(q)
    if service == "quat2zyx":
        x, y, z = v
        if not (-np.pi <= x <= np.pi and -np.pi / 2 <= y <= np.pi / 2 and -np.pi <= z <= np.pi):
            return f"angles out of range: {v}"
        if not np.allclose(zyx_matrix(x, y, z), expected.as_matrix(), rtol=0, atol=1e-13):
            return f"angles {v} are not the rotation of {q}"
        return None
    angle = np.linalg.norm(v)
    if angle > np.pi + 1e-12:
        return f"rotation vector longer than pi: {v}"
    if not np.allclose(Rotation.from_rotvec(v).as_matrix(), expected.as_matrix(), rtol=0, atol=1e-13):
        return f"rotation vector {v} is not the rotation of {q}"
    ref = expected.as_rotvec()
    if angle < np.pi - 1e-6 and not np.allclose(v, ref, rtol=1e-9, atol=1e-13):
        return f"rotation vector {v} differs from scipy {ref}"
    return None


def make_request(service, payload):
    if service == "rotmat2quat":
        return (Float64MultiArray(data=list(payload)),)
    return (Quaternion(*payload),)


class Worker(threading.Thread):
    """One client: its own persistent proxies, its own seeded stream of requests."""

    def __init__(self, index, seed, calls):
        super().__init__(name=f"client-{index}", daemon=True)
        self.rng = np.random.default_rng([seed, index])
        self.calls = calls
        self.done_calls = 0
        self.ok = 0
        self.rejected = 0
        self.kinds = Counter()        # (kind, detail) -> calls
        self.failures = []            # (call number, description), handed to the test thread
        self.current = None           # the request in flight, for a hang report
        self.call_started = None
        self.crash = None

    def run(self):
        try:
            proxies = {name: rospy.ServiceProxy(name, srv, persistent=True)
                       for name, srv in SERVICES.items()}
            for i in range(self.calls):
                service, payload, (kind, detail) = GENERATORS[self.rng.integers(len(GENERATORS))](self.rng)
                self.current = (service, payload, kind, detail)
                self.kinds[(kind, detail)] += 1
                self.call_started = time.monotonic()
                try:
                    response = proxies[service](*make_request(service, payload))
                except rospy.ServiceException as exc:
                    text = str(exc)
                    what = "quaternion" if service != "rotmat2quat" else "rotation matrix"
                    reason = text.split(REJECTED, 1)[1] if REJECTED in text else ""
                    if kind != "reject":
                        self.failures.append((i, f"{service}{payload} ({detail}) rejected: {text}"))
                    elif what not in reason or detail not in reason:
                        self.failures.append((i, f"{service}{payload}: wrong reason {text!r}, "
                                                 f"expected '{REJECTED}... {what} ... {detail}'"))
                    else:
                        self.rejected += 1
                else:
                    if kind == "reject":
                        self.failures.append((i, f"{service}{payload} accepted, expected "
                                                 f"rejection ({detail}): {response}"))
                    else:
                        problem = check_answer(service, payload, response)
                        if problem:
                            self.failures.append((i, f"{service}{payload} ({detail}): {problem}"))
                        else:
                            self.ok += 1
                self.done_calls = i + 1
                self.call_started = None
            for proxy in proxies.values():
                proxy.close()
        except BaseException:  # handed over to the test thread, which fails with it
            self.crash = traceback.format_exc()


class ServicesUnderLoadTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("reliability_services_test")
        for name in SERVICES:
            rospy.wait_for_service(name, timeout=60.0)

    def test_concurrent_hostile_clients(self):
        clients = rospy.get_param("~clients")
        calls = rospy.get_param("~calls_per_client")
        call_timeout = rospy.get_param("~call_timeout")
        seed = rospy.get_param("~seed")
        pid_before = node_pid(NODE)
        workers = [Worker(i, seed, calls) for i in range(clients)]
        start = time.monotonic()
        for w in workers:
            w.start()
        hung = None
        while any(w.is_alive() for w in workers) and hung is None:
            for w in workers:
                w.join(timeout=0.2)
                started = w.call_started
                if w.is_alive() and started is not None and time.monotonic() - started > call_timeout:
                    hung = (w.name, w.done_calls, w.current)
                    break
        elapsed = time.monotonic() - start
        self.assertIsNone(hung, f"a call did not return within {call_timeout} s: {hung}")
        crashes = [w.crash for w in workers if w.crash]
        self.assertEqual(crashes, [], "a client thread raised")
        failures = [(w.name, n, text) for w in workers for n, text in w.failures]
        total_ok = sum(w.ok for w in workers)
        total_rejected = sum(w.rejected for w in workers)
        total = sum(w.done_calls for w in workers)
        print(f"[reliability_services] {clients} clients x {calls} calls = {total} calls in "
              f"{elapsed:.1f} s ({total / elapsed:.0f} calls/s): {total_ok} valid answers correct, "
              f"{total_rejected} invalid requests rejected with the right reason, "
              f"{len(failures)} failures", file=sys.stderr)
        kinds = sum((w.kinds for w in workers), Counter())
        print("[reliability_services] requests by kind: " + ", ".join(
            f"{kind} {detail}: {n}" for (kind, detail), n in sorted(kinds.items())), file=sys.stderr)
        self.assertEqual(failures[:20], [], f"{len(failures)} wrong answers or rejections")
        self.assertEqual(total, clients * calls)
        self.assertEqual(total_ok + total_rejected, total)
        self.assertGreater(total_ok, 0)
        self.assertGreater(total_rejected, 0)
        # still the same process, still serving
        self.assertEqual(node_pid(NODE), pid_before, "rotation_converter died and was respawned")
        proxy = rospy.ServiceProxy("quat2zyx", quat2zyx)
        res = proxy(Quaternion(0.0, 0.0, np.sin(0.25), np.cos(0.25)))
        self.assertAlmostEqual(res.z.data, 0.5, places=12)


if __name__ == "__main__":
    rostest.rosrun(PKG, "reliability_services", ServicesUnderLoadTest)

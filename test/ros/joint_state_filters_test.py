#!/usr/bin/python3
"""The message logic of joint_state_guard and readings_5b on the hostile mix of the flood tests (joint_state_filters.test).

No node runs: JointStateGuard.filter and Readings5b.convert are called on every message of a
seeded reliability_fkine_flood_test.Plan (URDF readings, 5d joint names) and compared with what
is expected, written out here from the message alone:

* guard: no names and no positions, positions without names, names and positions of different
  lengths, a name twice -> nothing passed on (that kind); otherwise exactly the joints with a
  finite position, in order, header unchanged; none finite -> nothing (invalid position);
* readings_5b: the arm joints by name, converted: for every converted message the 5b model's
  frames A1..A5 (PyKDL DH chain) have the orientations of the 5d model's frames for the URDF
  readings (1e-9), stamps unchanged; an arm joint missing -> missing joints; non-finite arm
  position -> invalid position; layout problems as for the guard;
* Warnings: one log per kind per period, with the count of the events in between.
"""
import math
import unittest

import numpy as np
import rospy
import rostest

from cw1.models import JOINT_NAMES, YOUBOT_5B, YOUBOT_5D
from cw1_ros import joint_states as js
from cw1_ros.guard import JointStateGuard
from cw1_ros.readings_5b import Readings5b
from reliability_fkine_flood_test import Plan, kdl_frames

PKG = "cw1"


def layout_kind(msg):
    """The layout problem of a message (written out independently), or None."""
    if not msg.name:
        return js.UNNAMED if msg.position else js.EMPTY
    if len(msg.name) != len(msg.position):
        return js.LENGTH
    if len(set(msg.name)) != len(msg.name):
        return js.DUPLICATE
    return None


class JointStateFiltersTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.plan = Plan(YOUBOT_5D, 3000, 20261204, rospy.Time(1_700_000_000, 0), 0.75)

    def test_guard(self):
        guard = JointStateGuard(warn_period=5.0)
        seen = set()
        for msg, variant, _ in self.plan.items:
            out, dropped, skip = guard.filter(msg)
            kind = layout_kind(msg)
            if kind is not None:
                self.assertIsNone(out, variant)
                self.assertEqual(skip.kind, kind, variant)
                seen.add(kind)
                continue
            keep = [(n, p) for n, p in zip(msg.name, msg.position) if math.isfinite(p)]
            if not keep:
                self.assertIsNone(out, variant)
                self.assertEqual(skip.kind, js.INVALID)
                continue
            self.assertEqual(list(out.name), [n for n, _ in keep], variant)
            self.assertEqual(list(out.position), [p for _, p in keep], variant)
            self.assertEqual(out.header.stamp, msg.header.stamp)
            self.assertEqual(list(dropped), [n for n, p in zip(msg.name, msg.position)
                                             if not math.isfinite(p)])
            self.assertEqual(skip is None, not dropped)
            if dropped:
                self.assertIn("nan" if any(math.isnan(p) for p in msg.position) else "inf",
                              skip.detail)
                seen.add("dropped")
            self.assertFalse(out.velocity or out.effort)
        self.assertEqual(seen, {js.EMPTY, js.UNNAMED, js.LENGTH, js.DUPLICATE, "dropped"})

    def test_readings_5b(self):
        conv = Readings5b(warn_period=5.0)
        converted = 0
        for msg, variant, _ in self.plan.items:
            out, skip = conv.convert(msg)
            kind = layout_kind(msg)
            q = dict(zip(msg.name, msg.position)) if kind is None else {}
            if kind is None and not all(j in q for j in JOINT_NAMES):
                kind = js.MISSING
            if kind is None and not all(math.isfinite(q[j]) for j in JOINT_NAMES):
                kind = js.INVALID
            if kind is not None:
                self.assertIsNone(out, variant)
                self.assertEqual(skip.kind, kind, variant)
                continue
            self.assertIsNone(skip, variant)
            self.assertEqual(list(out.name), list(JOINT_NAMES))
            self.assertEqual(out.header.stamp, msg.header.stamp)
            q_urdf = [q[j] for j in JOINT_NAMES]
            R_5d = kdl_frames(YOUBOT_5D, q_urdf)[:, :3, :3]
            R_5b = kdl_frames(YOUBOT_5B, list(out.position))[:, :3, :3]
            np.testing.assert_allclose(R_5b, R_5d, rtol=0, atol=1e-9 if max(map(abs, q_urdf)) < 10 else 1e-6,
                                       err_msg=variant)
            converted += 1
        self.assertGreater(converted, 500)

    def test_warnings_are_throttled(self):
        logged = []
        w = js.Warnings(3600.0, log=lambda fmt, text, more: logged.append(text + more))
        for _ in range(5):
            w.warn("a", "first kind")
        w.warn("b", "second kind")
        self.assertEqual(logged, ["first kind", "second kind"])
        w0 = js.Warnings(0.0, log=lambda fmt, text, more: logged.append(text + more))
        w0.warn("a", "x")
        w0.warn("a", "x")
        self.assertEqual(logged[-2:], ["x", "x"])
        for bad in (-1.0, math.nan, math.inf, True, "5"):
            with self.assertRaises(ValueError):
                js.Warnings(bad)


if __name__ == "__main__":
    rostest.rosrun(PKG, "joint_state_filters", JointStateFiltersTest)

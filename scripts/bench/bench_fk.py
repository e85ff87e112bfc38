#!/usr/bin/python3
"""Benchmark of the forward kinematics of cw1.dh on the youBot 5d DH model.

Part 2  one configuration, all five frames as 4x4 arrays:
        cw1.dh.fkine vs PyKDL (a KDL chain built here from the same DH model:
        fill a JntArray, ChainFkSolverPos_recursive.JntToCart, read the frame
        out into numpy) and vs seed-style numpy code written here as the
        baseline (each frame recomputed from scratch with np.array-built 4x4
        link matrices multiplied by np.dot).
Part 3  a batch: end-effector (tool) poses of 100,000 configurations:
        cw1.dh.fkine_batch vs a PyKDL loop over the same configurations, with
        the peak memory of the call (tracemalloc).

Usage:  python scripts/bench/bench_fk.py [--quick]
Raw figures go to bench/bench_fk.json.
"""
import math
import os
import sys
import tracemalloc

import numpy as np
import PyKDL as kdl

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib as bl  # noqa: E402

from cw1.dh import fkine, fkine_batch, fkine_batch_all, fkine_poses, fkine_tool  # noqa: E402
from cw1.models import YOUBOT_5D  # noqa: E402

SEED = 20240602


# ------------------------------------------------- PyKDL chain from the DH data

def kdl_chain(model, with_tool=False):
    """A KDL chain equal to the DH model: one RotZ joint + Frame.DH per link.

    KDL's Joint(RotZ, scale, offset) turns by scale*q + offset, which is the
    model's theta_i(q) = polarity_i q_i + offset_i + theta_i.  A KDL Segment
    stores its tip relative to the joint's pose at q = 0 (pose(q) =
    J(q) J(0)^-1 f_tip), so the tip given is the DH link transform at q = 0,
    Frame.DH(a, alpha, d, offset_i + theta_i).  The base (and, for end-effector
    poses, the tool) are fixed segments.
    """
    def frame(m):
        m = np.asarray(m, dtype=float)
        return kdl.Frame(kdl.Rotation(*m[:3, :3].ravel()), kdl.Vector(*m[:3, 3]))

    chain = kdl.Chain()
    if not np.array_equal(model.base, np.eye(4)):
        chain.addSegment(kdl.Segment(kdl.Joint(kdl.Joint.Fixed), frame(model.base)))
    for i in range(len(model.a)):
        rest = float(model.offset[i] + model.theta[i])
        joint = kdl.Joint(kdl.Joint.RotZ, float(model.polarity[i]), rest)
        chain.addSegment(kdl.Segment(joint, kdl.Frame.DH(
            float(model.a[i]), float(model.alpha[i]), float(model.d[i]), rest)))
    if with_tool and not np.array_equal(model.tool, np.eye(4)):
        chain.addSegment(kdl.Segment(kdl.Joint(kdl.Joint.Fixed), frame(model.tool)))
    return chain


def kdl_read(f, out):
    """Copy a KDL Frame into a 4x4 numpy array (bottom row already 0 0 0 1)."""
    m, p = f.M, f.p
    out[0, :] = m[0, 0], m[0, 1], m[0, 2], p[0]
    out[1, :] = m[1, 0], m[1, 1], m[1, 2], p[1]
    out[2, :] = m[2, 0], m[2, 1], m[2, 2], p[2]


class KdlFk:
    """The PyKDL anchor: fill JntArray + JntToCart + read the frame(s) out."""

    def __init__(self, model, with_tool=False):
        self.chain = kdl_chain(model, with_tool)
        self.solver = kdl.ChainFkSolverPos_recursive(self.chain)
        self.n = len(model.a)
        self.q = kdl.JntArray(self.n)
        self.frame = kdl.Frame()
        self.skip = self.chain.getNrOfSegments() - self.n - (
            1 if with_tool and not np.array_equal(model.tool, np.eye(4)) else 0)
        self.out = np.zeros((self.n, 4, 4))
        self.out[:, 3, 3] = 1.0

    def all_frames(self, qs):
        q, f, out, solver = self.q, self.frame, self.out, self.solver
        for i in range(self.n):
            q[i] = qs[i]
        for i in range(self.n):
            solver.JntToCart(q, f, self.skip + i + 1)
            kdl_read(f, out[i])
        return out

    def end_frame(self, qs, out):
        q, f = self.q, self.frame
        for i in range(self.n):
            q[i] = qs[i]
        self.solver.JntToCart(q, f)
        kdl_read(f, out)
        return out

    def batch(self, Q):
        out = np.zeros((len(Q), 4, 4))
        out[:, 3, 3] = 1.0
        for k in range(len(Q)):
            self.end_frame(Q[k], out[k])
        return out


# --------------------------------------------- seed-style numpy (the baseline)

def seed_standard_dh(a, alpha, d, theta):
    """One DH link matrix, built with np.array from scalar trigonometry."""
    return np.array([
        [np.cos(theta), -np.sin(theta) * np.cos(alpha), np.sin(theta) * np.sin(alpha),
         a * np.cos(theta)],
        [np.sin(theta), np.cos(theta) * np.cos(alpha), -np.cos(theta) * np.sin(alpha),
         a * np.sin(theta)],
        [0, np.sin(alpha), np.cos(alpha), d],
        [0, 0, 0, 1]])


def seed_forward_kinematics(dh, joints, up_to_joint, base):
    """Frame up_to_joint recomputed from scratch: a chain of np.dot products."""
    T = base
    for i in range(up_to_joint):
        theta = dh["polarity"][i] * joints[i] + dh["offset"][i] + dh["theta"][i]
        T = np.dot(T, seed_standard_dh(dh["a"][i], dh["alpha"][i], dh["d"][i], theta))
    return T


def seed_model_dict(model):
    return {k: [float(v) for v in getattr(model, k)]
            for k in ("a", "alpha", "d", "theta", "polarity", "offset")}


def seed_all_frames(dh, joints, base, n=5):
    return [seed_forward_kinematics(dh, joints, i + 1, base) for i in range(n)]


# --------------------------------------------------------------- the parts

def sample_configs(model, n, rng):
    lo = np.where(np.isfinite(model.lower), model.lower, -math.pi)
    hi = np.where(np.isfinite(model.upper), model.upper, math.pi)
    return rng.uniform(lo, hi, size=(n, len(lo)))


def part_single(model, min_time):
    rng = np.random.default_rng(SEED)
    Q = sample_configs(model, 64, rng)
    q = Q[0]
    ql = [float(v) for v in q]
    qt = tuple(ql)          # what a sensor_msgs/JointState holds
    kfk = KdlFk(model)
    dh = seed_model_dict(model)
    base = np.array(model.base, dtype=float)
    ee = np.zeros((4, 4))
    ee[3, 3] = 1.0

    # the three compute the same frames (printed with the table)
    err_kdl = max(float(np.max(np.abs(kfk.all_frames(c) - fkine(model, c)))) for c in Q)
    err_seed = max(float(np.max(np.abs(np.array(seed_all_frames(dh, list(c), base))
                                       - fkine(model, c)))) for c in Q)

    lib, kdl_end, kdl_all = ("cw1.dh.fkine (array q)", "PyKDL: fill + JntToCart + read out (anchor)",
                             "PyKDL: fill + 5 x JntToCart + read out")
    seed_all = "seed-style numpy, per-frame from scratch (baseline)"
    rows = [
        (lib, "all 5", lambda: fkine(model, q)),
        ("cw1.dh.fkine (tuple q, as in a JointState)", "all 5", lambda: fkine(model, qt)),
        ("cw1.dh.fkine_poses (tuple q): positions + quaternions", "all 5",
         lambda: fkine_poses(model, qt)),
        ("cw1.dh.fkine_tool", "tool only", lambda: fkine_tool(model, q)),
        (kdl_all, "all 5", lambda: kfk.all_frames(ql)),
        (kdl_end, "last only", lambda: kfk.end_frame(ql, ee)),
        (seed_all, "all 5", lambda: seed_all_frames(dh, ql, base)),
        ("seed-style numpy, one chain product", "last only",
         lambda: seed_forward_kinematics(dh, ql, len(ql), base)),
    ]
    timed = bl.time_interleaved({label: fn for label, _, fn in rows}, min_time=min_time)
    times = {label: r["min"] for label, r in timed.items()}      # best of the rounds
    t_lib, t_kdl = times[lib], times[kdl_end]
    tab = bl.Table("Part 2 - FK of one configuration (youBot 5d DH model)",
                   ["method", "frames", "us per call", "time / cw1.dh.fkine"],
                   note=f"Best of 7 rounds in which every method ran in turn (the medians are "
                        f"in the JSON).  Agreement over 64 random configurations: max |PyKDL - "
                        f"cw1| = {err_kdl:.1e}, max |seed - cw1| = {err_seed:.1e}.  Speed-up of "
                        f"cw1.dh.fkine (all 5 frames) over PyKDL's end frame: "
                        f"{t_kdl / t_lib:.2f}x, over PyKDL's 5 frames: "
                        f"{times[kdl_all] / t_lib:.2f}x, over the seed-style code: "
                        f"{times[seed_all] / t_lib:.1f}x (> 1 means cw1 is faster).")
    for label, frames, _ in rows:
        tab.add(label, frames, bl.us(times[label]), bl.ratio(times[label], t_lib))
    tab.print()
    return {"us": {k: v * 1e6 for k, v in times.items()},
            "us_median": {k: r["median"] * 1e6 for k, r in timed.items()},
            "speedup_vs_pykdl_end": t_kdl / t_lib,
            "speedup_vs_pykdl_all": times[kdl_all] / t_lib,
            "speedup_vs_seed": times[seed_all] / t_lib,
            "max_abs_diff_pykdl": err_kdl, "max_abs_diff_seed": err_seed}, tab


def peak_memory(fn, *args):
    """tracemalloc peak (bytes) of one call of fn(*args), the result kept alive."""
    # a fresh start also starts the peak afresh (tracemalloc.reset_peak is Python 3.9+)
    if tracemalloc.is_tracing():
        tracemalloc.stop()
    tracemalloc.start()
    base, _ = tracemalloc.get_traced_memory()
    out = fn(*args)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del out
    return peak - base


def part_batch(model, n, n_seed):
    rng = np.random.default_rng(SEED + 1)
    Q = sample_configs(model, n, rng)
    kfk = KdlFk(model, with_tool=True)
    dh = seed_model_dict(model)
    base = np.array(model.base, dtype=float)
    tool = np.array(model.tool, dtype=float)

    def seed_loop(Qs):
        return np.array([np.dot(seed_forward_kinematics(dh, list(c), len(dh["a"]), base), tool)
                         for c in Qs])

    Qk = Q.tolist()
    timed = bl.time_interleaved({
        "cw1": lambda: fkine_batch(model, Q), "cw1_all": lambda: fkine_batch_all(model, Q),
        "kdl": lambda: kfk.batch(Qk), "seed": lambda: seed_loop(Qk[:n_seed])},
        number=1, repeat=5, warmup=True)
    # best of the rounds: this machine's stalls (Part 0 of bench_node) only ever add time
    t_lib, t_all, t_kdl, t_seed = (timed[k]["min"] for k in ("cw1", "cw1_all", "kdl", "seed"))
    mem = {"fkine_batch": peak_memory(fkine_batch, model, Q),
           "fkine_batch_all": peak_memory(fkine_batch_all, model, Q),
           "pykdl": peak_memory(kfk.batch, Qk)}
    err = float(np.max(np.abs(fkine_batch(model, Q) - kfk.batch(Qk))))
    err_all = float(np.max(np.abs(fkine_batch_all(model, Q[:200])[:, -1] @ tool
                                  - fkine_batch(model, Q[:200]))))
    out_mb = n * 16 * 8 / 1e6
    tab = bl.Table(f"Part 3 - FK batch, tool poses of N = {n:,} configurations",
                   ["method", "configurations/s", "time for N (ms)", "vs PyKDL loop",
                    "peak memory (MB)"],
                   note=f"Best of 5 rounds in which every method ran in turn (each timed call "
                        f"right after an untimed one).  "
                        f"Peak memory: tracemalloc peak during one call, output included "
                        f"(the (N,4,4) float64 result alone is {out_mb:.1f} MB).  "
                        f"max |cw1 - PyKDL| over the batch: {err:.1e}; fkine_batch_all's "
                        f"last frame @ tool vs fkine_batch: {err_all:.1e}.  The seed-style "
                        f"loop ran on the first {n_seed:,} configurations (its rate does not "
                        f"depend on N).")
    tab.add("cw1.dh.fkine_batch", bl.rate(n / t_lib) + "/s", bl.ms(t_lib, 1),
            bl.ratio(t_kdl, t_lib, 1), f"{mem['fkine_batch'] / 1e6:.1f}")
    tab.add("cw1.dh.fkine_batch_all (all 5 frames)", bl.rate(n / t_all) + "/s",
            bl.ms(t_all, 1), bl.ratio(t_kdl, t_all, 1), f"{mem['fkine_batch_all'] / 1e6:.1f}")
    tab.add("PyKDL loop: fill + JntToCart + read out (anchor)", bl.rate(n / t_kdl) + "/s",
            bl.ms(t_kdl, 1), "1.0x", f"{mem['pykdl'] / 1e6:.1f}")
    tab.add("seed-style numpy loop (baseline)", bl.rate(n_seed / t_seed) + "/s",
            bl.ms(t_seed * n / n_seed, 1) + " (scaled)",
            bl.ratio(t_kdl, t_seed * n / n_seed, 2), "-")
    tab.print()
    return {"n": n, "cw1_s": t_lib, "cw1_all_s": t_all, "pykdl_s": t_kdl,
            "seed_s_per_config": t_seed / n_seed, "cw1_per_s": n / t_lib,
            "speedup_vs_pykdl": t_kdl / t_lib, "peak_bytes": mem,
            "median_s": {k: r["median"] for k, r in timed.items()},
            "max_abs_diff_pykdl": err}, tab


def main(argv=None):
    args = bl.parser(__doc__.splitlines()[0]).parse_args(argv)
    info = bl.print_machine()
    model = YOUBOT_5D
    print(f"model: {model.name} ({model.source})")
    single, tab2 = part_single(model, 0.02 if args.quick else 0.25)
    n = 2_000 if args.quick else 100_000
    batch, tab3 = part_batch(model, n, 200 if args.quick else 5_000)
    bl.save_json("bench_fk", {"machine": info, "quick": args.quick, "single": single,
                              "batch": batch, "tables": [tab2.as_dict(), tab3.as_dict()]},
                 args.out_dir)


if __name__ == "__main__":
    main()

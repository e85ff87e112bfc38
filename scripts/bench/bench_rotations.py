#!/usr/bin/python3
"""Benchmark of the rotation conversions of cw1.rotations against scipy.

Part 4a  batch: 10^6 quaternions -> Z-Y-X Euler angles and -> rotation vectors,
         cw1.rotations vs scipy.spatial.transform.Rotation (the anchor) and a
         textbook vectorised numpy formula written here for reference.
Part 4b  single call: quat_to_zyx, quat_to_rotvec, matrix_to_quat in
         microseconds per call vs scipy on one rotation.
Part 4c  accuracy where the conversions are ill-conditioned (gimbal lock,
         rotation angle near 0 and pi): max entry error of the matrix rebuilt
         from the result against the matrix of the input, next to scipy.

Usage:  python scripts/bench/bench_rotations.py [--quick]
Raw figures go to bench/bench_rotations.json.
"""
import math
import os
import sys
import warnings

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib as bl  # noqa: E402

from cw1.rotations import matrix_to_quat, quat_to_rotvec, quat_to_zyx  # noqa: E402

SEED = 20240601


# ------------------------------------------------------------- references

def quat_matrices(q):
    """(N,4) unit quaternions (x, y, z, w) -> (N,3,3) rotation matrices."""
    x, y, z, w = q.T
    m = np.empty((len(q), 3, 3))
    m[:, 0, 0] = 1 - 2 * (y * y + z * z)
    m[:, 0, 1] = 2 * (x * y - z * w)
    m[:, 0, 2] = 2 * (x * z + y * w)
    m[:, 1, 0] = 2 * (x * y + z * w)
    m[:, 1, 1] = 1 - 2 * (x * x + z * z)
    m[:, 1, 2] = 2 * (y * z - x * w)
    m[:, 2, 0] = 2 * (x * z - y * w)
    m[:, 2, 1] = 2 * (y * z + x * w)
    m[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def zyx_matrices(a):
    """(N,3) angles (x, y, z) -> Rz(z) @ Ry(y) @ Rx(x), (N,3,3)."""
    cx, sx = np.cos(a[:, 0]), np.sin(a[:, 0])
    cy, sy = np.cos(a[:, 1]), np.sin(a[:, 1])
    cz, sz = np.cos(a[:, 2]), np.sin(a[:, 2])
    m = np.empty((len(a), 3, 3))
    m[:, 0, 0] = cz * cy
    m[:, 0, 1] = cz * sy * sx - sz * cx
    m[:, 0, 2] = cz * sy * cx + sz * sx
    m[:, 1, 0] = sz * cy
    m[:, 1, 1] = sz * sy * sx + cz * cx
    m[:, 1, 2] = sz * sy * cx - cz * sx
    m[:, 2, 0] = -sy
    m[:, 2, 1] = cy * sx
    m[:, 2, 2] = cy * cx
    return m


def rotvec_matrices(v):
    """(N,3) rotation vectors -> (N,3,3) by the Rodrigues formula."""
    th = np.linalg.norm(v, axis=1)
    safe = np.where(th > 0, th, 1.0)
    k = v / safe[:, None]
    kx, ky, kz = k.T
    K = np.zeros((len(v), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -kz, ky, -kx
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = kz, -ky, kx
    s, c = np.sin(th)[:, None, None], (1 - np.cos(th))[:, None, None]
    return np.eye(3) + s * K + c * (K @ K)


def normalise(q):
    return q / np.linalg.norm(q, axis=1)[:, None]


# ---------------------------------------------- textbook formulas (reference)

def textbook_zyx(q):
    """Vectorised textbook formula: atan2 / clipped arcsin of quaternion products."""
    q = normalise(q)
    x, y, z, w = q.T
    out = np.empty((len(q), 3))
    out[:, 0] = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    out[:, 1] = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    out[:, 2] = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return out


def textbook_rotvec(q):
    """Vectorised textbook formula: theta = 2 atan2(|v|, |w|), v scaled by theta/|v|."""
    q = normalise(q)
    q = q * np.where(q[:, 3] < 0, -1.0, 1.0)[:, None]
    n = np.linalg.norm(q[:, :3], axis=1)
    th = 2 * np.arctan2(n, q[:, 3])
    scale = np.where(n > 1e-12, th / np.where(n > 1e-12, n, 1.0), 2.0)
    return q[:, :3] * scale[:, None]


def seed_zyx(x, y, z, w):
    """The coursework's single-quaternion formula (pure math, no checks)."""
    return (math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x)))),
            math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def seed_rotvec(x, y, z, w):
    """The coursework's single-quaternion formula: theta = 2 acos(w)."""
    th = 2 * math.acos(max(-1.0, min(1.0, w)))
    if th == 0:
        return 0.0, 0.0, 0.0
    s = math.sqrt(1 - w * w)
    return th * x / s, th * y / s, th * z / s


# -------------------------------------------------------------- test sets

def gimbal_quaternions(rng, n=2000):
    """Quaternions with pitch at +-pi/2 exactly and within 1e-7 .. 1e-12 of it."""
    offsets = np.array([0.0, 1e-12, -1e-12, 1e-9, -1e-9, 1e-7, -1e-7])
    pitch = np.concatenate([np.full(n, s * math.pi / 2 - s * o)
                            for s in (1.0, -1.0) for o in offsets])
    m = len(pitch)
    yaw = rng.uniform(-math.pi, math.pi, m)
    roll = rng.uniform(-math.pi, math.pi, m)
    r = Rotation.from_euler("ZYX", np.stack([yaw, pitch, roll], axis=1))
    return r.as_quat()


def angle_quaternions(rng, angles, n=2000):
    """Quaternions of rotations by the given angles about random axes."""
    th = np.repeat(angles, n)
    k = rng.normal(size=(len(th), 3))
    k /= np.linalg.norm(k, axis=1)[:, None]
    return np.concatenate([k * np.sin(th / 2)[:, None], np.cos(th / 2)[:, None]], axis=1)


def max_err(a, b):
    return float(np.max(np.abs(a - b)))


# ------------------------------------------------------------------- parts

def part_batch(n, info):
    rng = np.random.default_rng(SEED)
    q = normalise(rng.normal(size=(n, 4)))
    results = {}
    tables = []
    for what, lib, sp, tb in (
            ("Z-Y-X Euler", quat_to_zyx,
             lambda a: Rotation.from_quat(a).as_euler("ZYX"), textbook_zyx),
            ("rotation vector", quat_to_rotvec,
             lambda a: Rotation.from_quat(a).as_rotvec(), textbook_rotvec)):
        timed = bl.time_interleaved({"scipy": lambda: sp(q), "cw1": lambda: lib(q),
                                     "textbook": lambda: tb(q)}, number=1, repeat=3,
                                    warmup=True)
        # best of the rounds: this machine's stalls only ever add time
        t_sp, t_lib, t_tb = (timed[k]["min"] for k in ("scipy", "cw1", "textbook"))
        # the three must agree on generic input (scipy's Euler order is z, y, x)
        ref = sp(q)[:, ::-1] if what.startswith("Z") else sp(q)
        agree = max_err(lib(q), ref)
        tab = bl.Table(f"Part 4a - batch quaternion -> {what}, N = {n:,}",
                       ["method", "quaternions/s", "time for N (ms)", "vs scipy"],
                       note=f"Best of 3 rounds in which the three ran in turn on the same "
                            f"random unit quaternions, each timed call right after an untimed "
                            f"one (memory already mapped).  max |cw1 - scipy| over the batch: "
                            f"{agree:.1e} rad")
        for label, t in (("scipy Rotation (anchor)", t_sp),
                         ("cw1.rotations", t_lib),
                         ("textbook numpy formula (reference)", t_tb)):
            tab.add(label, bl.rate(n / t) + "/s", bl.ms(t, 1), bl.ratio(t_sp, t))
        tab.print()
        tables.append(tab)
        results[what] = {"n": n, "scipy_s": t_sp, "cw1_s": t_lib, "textbook_s": t_tb,
                         "cw1_per_s": n / t_lib, "scipy_per_s": n / t_sp,
                         "speedup_vs_scipy": t_sp / t_lib, "max_abs_diff_vs_scipy": agree,
                         "median_s": {k: r["median"] for k, r in timed.items()}}
    return results, tables


def part_single(min_time):
    q = (0.1826, 0.3651, 0.5477, 0.7303)
    qa = np.array(q)
    R = quat_matrices(normalise(qa[None]))[0]
    R9 = tuple(R.ravel())
    cases = [
        ("quat_to_zyx(4-tuple)", quat_to_zyx, (q,),
         lambda: Rotation.from_quat(qa).as_euler("ZYX"), lambda: seed_zyx(*q)),
        ("quat_to_rotvec(4-tuple)", quat_to_rotvec, (q,),
         lambda: Rotation.from_quat(qa).as_rotvec(), lambda: seed_rotvec(*q)),
        ("matrix_to_quat(3x3 array)", matrix_to_quat, (R,),
         lambda: Rotation.from_matrix(R).as_quat(), None),
        ("matrix_to_quat(9-tuple)", matrix_to_quat, (R9,),
         lambda: Rotation.from_matrix(R).as_quat(), None),
    ]
    tab = bl.Table("Part 4b - single call (us per call)",
                   ["function", "cw1 (us)", "scipy (us)", "scipy / cw1",
                    "bare math formula, no checks (us)"],
                   note="Best of 7 rounds in which cw1, scipy and the bare formula ran in turn.  "
                        "scipy: Rotation.from_quat(q).as_euler('ZYX') / .as_rotvec(), "
                        "Rotation.from_matrix(R).as_quat(); bare formula: the coursework's "
                        "unchecked atan2/asin and 2 acos(w) expressions, for scale.")
    results = {}
    for label, fn, args, sp, bare in cases:
        fns = {"cw1": (lambda fn=fn, args=args: fn(*args)), "scipy": sp}
        if bare:
            fns["bare"] = bare
        timed = bl.time_interleaved(fns, min_time=min_time)
        t, ts = timed["cw1"]["min"], timed["scipy"]["min"]        # best of the rounds
        tb = timed["bare"]["min"] if bare else float("nan")
        tab.add(label, bl.us(t), bl.us(ts), bl.ratio(ts, t, 1), bl.us(tb) if bare else "-")
        results[label] = {"cw1_s": t, "scipy_s": ts, "bare_s": tb}
    tab.print()
    return results, tab


def part_accuracy():
    rng = np.random.default_rng(SEED + 1)
    results = {}
    tab = bl.Table("Part 4c - accuracy at the singularities "
                   "(max entry error of the rebuilt matrix)",
                   ["case", "inputs", "cw1.rotations", "scipy", "textbook formula"],
                   note="Error = max |R(result) - R(input)| over the set; R(angles) = "
                        "Rz(z) Ry(y) Rx(x), R(rotvec) by Rodrigues, R(q) from the quaternion, "
                        "all in float64 (their own rounding is ~1e-16).")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy warns at gimbal lock
        # Euler angles at and near gimbal lock
        q = gimbal_quaternions(rng)
        Rq = quat_matrices(normalise(q))
        e_lib = max_err(zyx_matrices(quat_to_zyx(q)), Rq)
        e_sp = max_err(zyx_matrices(Rotation.from_quat(q).as_euler("ZYX")[:, ::-1]), Rq)
        e_tb = max_err(zyx_matrices(textbook_zyx(q)), Rq)
        tab.add("quat -> Z-Y-X, pitch = +-pi/2 and +-(1e-12..1e-7) from it", len(q),
                f"{e_lib:.1e}", f"{e_sp:.1e}", f"{e_tb:.1e}")
        results["zyx_gimbal"] = {"n": len(q), "cw1": e_lib, "scipy": e_sp, "textbook": e_tb}
        # rotation vector near 0 and near pi
        for name, angles in (("quat -> rotvec, angle 0 and 1e-12..1e-6", [0.0, 1e-12, 1e-9, 1e-6]),
                             ("quat -> rotvec, angle pi and pi - (1e-12..1e-6)",
                              [math.pi, math.pi - 1e-12, math.pi - 1e-9, math.pi - 1e-6])):
            q = angle_quaternions(rng, np.array(angles))
            Rq = quat_matrices(normalise(q))
            e_lib = max_err(rotvec_matrices(quat_to_rotvec(q)), Rq)
            e_sp = max_err(rotvec_matrices(Rotation.from_quat(q).as_rotvec()), Rq)
            e_tb = max_err(rotvec_matrices(textbook_rotvec(q)), Rq)
            tab.add(name, len(q), f"{e_lib:.1e}", f"{e_sp:.1e}", f"{e_tb:.1e}")
            results[name] = {"n": len(q), "cw1": e_lib, "scipy": e_sp, "textbook": e_tb}
        # matrix -> quaternion near a half turn (trace -1), where acos(trace) fails
        q = angle_quaternions(rng, np.array([math.pi, math.pi - 1e-9, math.pi - 1e-6, 1e-9]))
        R = quat_matrices(normalise(q))
        e_lib = max_err(quat_matrices(matrix_to_quat(R)), R)
        e_sp = max_err(quat_matrices(Rotation.from_matrix(R).as_quat()), R)
        # textbook: w from the trace, vector part from the skew part
        w = np.sqrt(np.clip(1 + np.trace(R, axis1=1, axis2=2), 0, None)) / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0],
                          R[:, 1, 0] - R[:, 0, 1]], axis=1) / (4 * w)[:, None]
            e_tb = max_err(quat_matrices(np.concatenate([v, w[:, None]], axis=1)), R)
        tab.add("matrix -> quat, angle pi, pi - 1e-9, pi - 1e-6, 1e-9", len(q),
                f"{e_lib:.1e}", f"{e_sp:.1e}", "nan" if e_tb != e_tb else f"{e_tb:.1e}")
        results["matrix_to_quat_halfturn"] = {"n": len(q), "cw1": e_lib, "scipy": e_sp,
                                              "textbook": e_tb}
    tab.print()
    return results, tab


def main(argv=None):
    args = bl.parser(__doc__.splitlines()[0]).parse_args(argv)
    info = bl.print_machine()
    n = 10_000 if args.quick else 1_000_000
    batch, tabs = part_batch(n, info)
    single, tab_s = part_single(0.02 if args.quick else 0.2)
    acc, tab_a = part_accuracy()
    bl.save_json("bench_rotations", {
        "machine": info, "quick": args.quick, "batch": batch, "single": single,
        "accuracy": acc, "tables": [t.as_dict() for t in tabs + [tab_s, tab_a]]},
        args.out_dir)


if __name__ == "__main__":
    main()

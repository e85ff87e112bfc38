"""Checker results written by hand for the report and marks tests: Q5 parts with the DH table
read off the frames (the ``"table"`` of the --json result) for the usual patterns, and Q4 parts.

The 5b reference is the coursework figure's table (a, alpha, d, theta offset per row):
(0, -pi/2, 0.147, 0), (0.155, 0, 0, -pi/2), (0.135, 0, 0, 0), (0, -pi/2, 0, -pi/2),
(0, 0, 0.218, 0), every row driven by its own joint with sign +1.
"""
import copy
import math

PI = math.pi
REF_5B = [(0.0, -PI / 2, 0.147, 0.0), (0.155, 0.0, 0.0, -PI / 2), (0.135, 0.0, 0.0, 0.0),
          (0.0, -PI / 2, 0.0, -PI / 2), (0.0, 0.0, 0.218, 0.0)]
Q4_CHECKS = ["field layout", "identity", "random", "q and -q", "pitch +-90 deg", "pitch within 1e-7 of +-90 deg",
             "tiny angles", "half turns", "w < 0"]
GIBBS = "the classical Rodrigues parameters tan(theta/2)·u, not the rotation vector theta·u"


def rows(values=REF_5B, sign=1, form="standard"):
    return [{"row": i + 1, "joint": "arm_joint_%d" % (i + 1), "sign": sign, "form": form,
             "a": a, "alpha": al, "d": d, "theta": th, "residual": {"position": 1e-9, "angle": 1e-9}}
            for i, (a, al, d, th) in enumerate(values)]


def diff(row, param, student, reference, words):
    return {"row": row, "param": param, "student": student, "reference": reference, "words": words}


EVERY_JOINT = ("every joint turns the other way: θi − qi (polarity: the frames follow arm_joint_1 .. "
               "arm_joint_5 turned the other way)")
MODIFIED = "modified (Craig) DH frames; the question asks for standard DH (A_i = Rz(θi)·Tz(di)·Tx(ai)·Rx(αi))"
D1 = "d1 = 0.075 m; the figure's is 0.147 m"
A2 = "a2 = 0.15 m; the figure's is 0.155 m"


def backwards_diffs(whole=False):
    """Every joint turning the other way: one difference per row (or one for the whole table)."""
    if whole:
        return [diff(None, "sign", -1, 1, EVERY_JOINT)]
    return [diff(r, "sign", -1, 1, "arm_joint_%d turns the other way: θ%d - q%d" % (r, r, r)) for r in range(1, 6)]


def q5_part(key, differences=(), student=None, causes=(), geometry="fail", extra_checks=(), table=True):
    """A Q5 part (--json entry): frames found, its level (a) check (its cause: the causes
    joined with '; ', as the checker joins them), level (b) advice unless the table is right,
    and the table."""
    a_name, b_name = ("5b geometry (a)", "5b model (b)") if key == "q5b" else ("5d DH frames (a)",
                                                                              "5d joint positions (b)")
    checks = [{"name": "frames found", "status": "pass", "detail": "five frames", "cause": ""},
              {"name": a_name, "status": geometry, "detail": "8 of 21 properties violated" if geometry == "fail"
               else "21 properties hold", "cause": "; ".join(causes) if geometry == "fail" else ""},
              {"name": b_name, "status": "advice" if geometry == "fail" else "pass", "detail": "frames differ",
               "cause": ""}] + list(extra_checks)
    failed = geometry == "fail" or any(c["status"] == "fail" for c in extra_checks)
    part = {"part": key, "verdict": "fail" if failed else "pass",
            "names": ["arm%s_link_%d" % (key[1:], i) for i in range(1, 6)], "checks": checks}
    if table:
        part["table"] = {"student": student if student is not None else rows(),
                         "reference": rows(), "differences": list(differences)}
    return part


def with_values(changes):
    """REF_5B with {(row, param): value} changed."""
    out = [list(r) for r in REF_5B]
    for (row, param), value in changes.items():
        out[row - 1][("a", "alpha", "d", "theta").index(param)] = value
    return [tuple(r) for r in out]


def pattern(name, key="q5b"):
    """The Q5 part of a pattern: right, backwards, backwards_whole, one_length, backwards_two_lengths,
    modified, millimetres, no_frames."""
    if name == "right":
        return q5_part(key, geometry="pass")
    if name in ("backwards", "backwards_whole"):
        return q5_part(key, backwards_diffs(name == "backwards_whole"), rows(sign=-1), [EVERY_JOINT])
    if name == "one_length":
        return q5_part(key, [diff(1, "d", 0.075, 0.147, D1)], rows(with_values({(1, "d"): 0.075})), [D1])
    if name == "backwards_two_lengths":
        return q5_part(key, backwards_diffs() + [diff(1, "d", 0.075, 0.147, D1), diff(2, "a", 0.15, 0.155, A2)],
                       rows(with_values({(1, "d"): 0.075, (2, "a"): 0.15}), sign=-1), [EVERY_JOINT, D1, A2])
    if name == "modified":
        shifted = [(0.0, 0.0, 0.147, 0.0), (0.0, -PI / 2, 0.0, -PI / 2), (0.155, 0.0, 0.0, 0.0),
                   (0.135, 0.0, 0.0, -PI / 2), (0.0, -PI / 2, 0.218, 0.0)]
        return q5_part(key, [diff(r, "form", "modified", "standard", "row %d is a modified (Craig) DH link "
                                  "Rx(α)·Tx(a)·Rz(θ)·Tz(d)" % r) for r in range(1, 6)],
                       rows(shifted, form="modified"), [MODIFIED])
    if name == "millimetres":
        mm = [(a * 1000, al, d * 1000, th) for a, al, d, th in REF_5B]
        return q5_part(key, [diff(r, "form", "millimetres", "standard", "frame %d's lengths in millimetres" % r)
                             for r in range(1, 6)], rows(mm, form="millimetres"),
                       ["lengths in millimetres: the frames' origins are 1000 times the arm's (tf lengths are metres)"])
    if name == "no_frames":
        return {"part": key, "verdict": "missing", "names": [], "checks": [
            {"name": "frames found", "status": "fail", "detail": "no five frames", "cause": ""},
            {"name": "process", "status": "fail", "detail": "the node ended",
             "cause": "NameError: name 'youbot_dh' is not defined (cw1q5b_node.py line 42)"}]}
    raise KeyError(name)


def q4_part(key, statuses=None, causes=None, detail="9 of 10 cases wrong"):
    """A Q4 part: every check passes unless named in statuses ({check: status}); causes:
    {check: cause}."""
    statuses, causes = statuses or {}, causes or {}
    checks = [{"name": n, "status": statuses.get(n, "pass"), "detail": detail if statuses.get(n) else "1 case right",
               "cause": causes.get(n, "")} for n in Q4_CHECKS]
    return {"part": key, "verdict": "fail" if "fail" in statuses.values() else "pass", "names": ["/" + key],
            "checks": checks}


def gibbs_part():
    """quat2rodrigues returning tan(theta/2)·u: what the checker's library gives it (every
    category fails with that cause but field layout and identity, where both agree)."""
    failing = Q4_CHECKS[2:]
    return q4_part("q4_rodrigues", {n: "fail" for n in failing}, {n: GIBBS for n in failing})


def result(parts):
    return {"schema": 1, "exit_status": 1, "parts": copy.deepcopy(parts), "processes": [], "errors": []}

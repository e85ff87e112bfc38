"""Tests of cw1.checking.q4, the grading of the rotation services.

Answers to grade come from an independent reference (scipy's Rotation, mpmath) and from
hand-written versions of the usual student mistakes.  Every mistake must fail in its own
category and be named (only when it explains the answers); every right answer must pass.
"""
import math
import warnings

import numpy as np
import pytest
import mpmath as mp
from scipy_ref import Rotation, rotation_as_matrix, rotation_from_matrix, rotation_magnitude

from cw1 import checking as ck, rotations

PI = math.pi
CASES = ck.quaternion_cases(seed=0)
BY_NAME = ck.map_layout([("q", "geometry_msgs/Quaternion")], "quaternion")
ARRAY = ck.map_layout([("q", "float64[4]")], "quaternion")
OUT64 = ck.map_layout([("x", "std_msgs/Float64"), ("y", "std_msgs/Float64"), ("z", "std_msgs/Float64")], "zyx")
OUT32 = ck.map_layout([("x", "std_msgs/Float32"), ("y", "std_msgs/Float32"), ("z", "std_msgs/Float32")], "zyx")
REQ32 = ck.map_layout([("x", "float32"), ("y", "float32"), ("z", "float32"), ("w", "float32")], "quaternion")


# ------------------------------------------------------------------------------------------
# cases
# ------------------------------------------------------------------------------------------
def test_cases_cover_every_category_and_are_seeded():
    assert {c.category for c in CASES} == set(ck.ROTATION_CATEGORIES)
    assert [c.value for c in ck.quaternion_cases(seed=0)] == [c.value for c in CASES]
    assert [c.value for c in ck.quaternion_cases(seed=1)] != [c.value for c in CASES]
    assert len({c.label for c in CASES}) == len(CASES)


def exact_pitch(q):
    """Z-Y-X pitch of q in 50-digit arithmetic (atan2 of sin and cos, no cancellation)."""
    mp.mp.dps = 50
    x, y, z, w = (mp.mpf(float(v)) for v in q)
    n2 = x * x + y * y + z * z + w * w
    s = 2 * (w * y - x * z) / n2
    c = mp.sqrt(((w * w + x * x - y * y - z * z) / n2) ** 2 + (2 * (x * y + w * z) / n2) ** 2)
    return float(mp.atan2(s, c))


def test_case_contents_by_scipy():
    for c in CASES:
        q = np.array(c.value)
        pitch = exact_pitch(q)
        if c.category == ck.GIMBAL:
            assert abs(abs(pitch) - PI / 2) < 1e-7
        elif c.category == ck.NEAR_GIMBAL:
            assert 5e-9 < PI / 2 - abs(pitch) < 2e-7
        elif c.category == ck.TINY:
            assert 1e-10 < rotation_magnitude(Rotation.from_quat(q)) < 1e-8
        elif c.category == ck.HALF_TURN:
            assert abs(rotation_magnitude(Rotation.from_quat(q)) - PI) < 1e-12
        elif c.category == ck.NEGATIVE_W:
            assert q[3] < 0
        elif c.category == ck.NON_UNIT:
            assert abs(np.linalg.norm(q) - 1.0) > 0.4
        if c.category != ck.NON_UNIT:
            assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    signs = [c for c in CASES if c.category == ck.SIGN]
    by_label = {c.label: c for c in signs}
    for c in signs:
        np.testing.assert_array_equal(np.array(by_label[c.pair].value), -np.array(c.value))


def test_non_unit_cases_have_both_signs_of_w():
    non_unit = [c for c in CASES if c.category == ck.NON_UNIT]
    for sign in (1, -1):
        scales = sorted(np.linalg.norm(c.value) for c in non_unit if sign * c.value[3] > 0)
        np.testing.assert_allclose(scales, [1e-3, 0.5, 2.0, 1e3], rtol=1e-12)


# ------------------------------------------------------------------------------------------
# reference answers and the usual mistakes
# ------------------------------------------------------------------------------------------
def scipy_zyx(q):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")           # scipy's gimbal-lock warning
        z, y, x = Rotation.from_quat(np.array(q)).as_euler("ZYX")
    return (x, y, z)


def scipy_rotvec(q):
    return tuple(Rotation.from_quat(np.array(q)).as_rotvec())


def matrix(q):
    return rotation_as_matrix(Rotation.from_quat(np.array(q)))


def textbook_zyx(q):
    x, y, z, w = np.array(q) / np.linalg.norm(q)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(2 * (w * y - z * x))          # raises past +-1, as in the seed report
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def atan_ratio_zyx(q):
    """A reader by name whose only mistake is atan(a/b) for roll and yaw (quadrant lost)."""
    R = matrix(q)
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    with np.errstate(all="ignore"):                  # 0/0 at gimbal lock gives nan, as in a node
        return math.atan(R[2, 1] / R[2, 2]), pitch, math.atan(R[1, 0] / R[0, 0])


def asin_over_cos_zyx(q):
    """roll and yaw from asin of a sine divided by cos(pitch): +-pi - angle for |angle| > pi/2."""
    R = matrix(q)
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    c = math.cos(pitch)
    return (math.asin(max(-1.0, min(1.0, R[2, 1] / c))), pitch, math.asin(max(-1.0, min(1.0, R[1, 0] / c))))


def xyz_zyx(q):
    """An X-Y-Z decomposition, R = Rx(x) Ry(y) Rz(z) (scipy's intrinsic "XYZ")."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tuple(Rotation.from_quat(np.array(q)).as_euler("XYZ"))


def acos_rotvec(q):
    x, y, z, w = np.array(q) / np.linalg.norm(q)
    theta = 2 * math.acos(w)
    if theta == 0:
        return (0.0, 0.0, 0.0)
    s = math.sqrt(1 - w * w)
    if s == 0:
        raise ZeroDivisionError("float division by zero")
    return (theta * x / s, theta * y / s, theta * z / s)


def gibbs_rotvec(q):
    q = np.array(q) / np.linalg.norm(q)
    return tuple(q[:3] / q[3])


def vector_part_rotvec(q):
    return tuple(np.array(q)[:3] / np.linalg.norm(q))


def axis_rotvec(q):
    v = np.array(scipy_rotvec(q))
    return tuple(v / np.linalg.norm(v)) if np.linalg.norm(v) else (0.0, 0.0, 1.0)


def answers(fn, cases=CASES, delivered=None):
    out = []
    for c in cases:
        value = delivered.delivered(c.value) if delivered is not None else c.value
        try:
            out.append(tuple(float(v) for v in fn(value)))
        except (ValueError, ZeroDivisionError) as exc:
            out.append("service error: service cannot process request: %s" % exc)
    return out


def grade(service, fn, request=None, response=None):
    return {c.name: c for c in ck.grade_rotation_service(service, "Q4", CASES, answers(fn), request, response)}


def failing(checks):
    return {name for name, c in checks.items() if c.status == ck.FAIL}


# ------------------------------------------------------------------------------------------
# right answers
# ------------------------------------------------------------------------------------------
def test_scipy_answers_pass():
    checks = grade("quat2rodrigues", scipy_rotvec)
    assert {c.status for c in checks.values()} == {ck.PASS}, {n: c.summary for n, c in checks.items()}
    # scipy's as_euler loses about 2e-7 next to gimbal lock and for 1e-9 rad: advice, not failure
    checks = grade("quat2zyx", scipy_zyx)
    assert {n for n, c in checks.items() if c.status != ck.PASS} <= {ck.NEAR_GIMBAL, ck.TINY}
    assert {c.status for c in checks.values()} <= {ck.PASS, ck.ADVICE}


def test_library_answers_pass_everything():
    for service, fn in (("quat2zyx", rotations.quat_to_zyx), ("quat2rodrigues", rotations.quat_to_rotvec)):
        checks = grade(service, fn, BY_NAME, OUT64)
        assert {c.status for c in checks.values()} == {ck.PASS}, {n: c.summary for n, c in checks.items()}


@pytest.mark.parametrize("service, fn", [("quat2zyx", scipy_zyx), ("quat2rodrigues", scipy_rotvec)])
def test_float32_response_right_to_float32_passes(service, fn):
    def rounded(q):
        return tuple(float(np.float32(v)) for v in fn(q))
    checks = grade(service, rounded, BY_NAME, OUT32)
    assert {c.status for c in checks.values()} == {ck.PASS}, {n: c.summary for n, c in checks.items()}
    # the same numbers judged as float64 fields: pi rounded up by float32 is past the range
    checks = grade(service, rounded, BY_NAME, OUT64)
    assert ck.HALF_TURN in failing(checks) or ck.GIMBAL in failing(checks)


def test_float32_request_judged_against_the_delivered_input():
    # a node computing exactly from the float32 numbers it received
    fn = rotations.quat_to_rotvec
    ans = answers(fn, delivered=REQ32)
    checks = ck.grade_rotation_service("quat2rodrigues", "Q4", CASES, ans, REQ32, OUT64)
    assert {c.status for c in checks} == {ck.PASS}, {c.name: c.summary for c in checks}
    # the input shown in a failure is the delivered one
    bad = list(ans)
    bad[1] = (9.0, 9.0, 9.0)
    fails = [c for c in ck.grade_rotation_service("quat2rodrigues", "Q4", CASES, bad, REQ32, OUT64)
             if c.status == ck.FAIL]
    assert fails[0].failures[0].given == ck.format_numbers(REQ32.delivered(CASES[1].value))


def test_range_slack_around_the_singularities():
    """+-1e-7 around pi and pi/2: past the float64 slack, within the float32 one."""
    s = math.sqrt(0.5)
    lock = (0.0, s, 0.0, s)                                   # pitch +90 deg
    for answer in ((0.0, PI / 2 + 1e-7, 0.0), (0.0, PI / 2 - 1e-7, 0.0)):
        v64 = ck.judge_zyx(lock, answer)
        v32 = ck.judge_zyx(lock, answer, slack=OUT32.range_slack, precision=OUT32.precision_tol)
        if answer[1] > PI / 2:
            assert not v64.ok and "outside the Z-Y-X ranges" in v64.why
        else:
            assert v64.ok and not v64.precise                 # 1e-7 off: advice, not failure
        assert v32.ok and v32.precise
    half = (1.0, 0.0, 0.0, 0.0)
    assert not ck.judge_rotvec(half, (PI + 1e-7, 0, 0)).ok
    assert ck.judge_rotvec(half, (PI + 1e-7, 0, 0), slack=OUT32.range_slack).ok
    assert ck.judge_rotvec(half, (PI - 1e-7, 0, 0)).ok
    assert not ck.judge_rotvec(half, (PI - 3e-7, 0, 0)).precise       # right, but advice
    assert ck.judge_rotvec(half, (PI - 3e-7, 0, 0), precision=OUT32.precision_tol).precise


# ------------------------------------------------------------------------------------------
# tiny angles
# ------------------------------------------------------------------------------------------
TINY_Q = rotations.rotvec_to_quat((1e-9 / math.sqrt(3),) * 3)
TINY_V = np.array(scipy_rotvec(TINY_Q))


@pytest.mark.parametrize("answer, status, words", [
    (TINY_V, ck.PASS, ""),
    (TINY_V * (1 + 5e-8), ck.PASS, ""),
    (TINY_V * (1 + 5e-7), ck.ADVICE, ""),                       # less precise than 1e-7
    (TINY_V * (1 + 1e-4), ck.ADVICE, "imprecisely"),
    (TINY_V * 1.05, ck.ADVICE, "imprecisely"),
    (np.zeros(3), ck.ADVICE, "tiny rotation returned as zero"),
    (TINY_V * 1e-4, ck.ADVICE, "tiny rotation returned as zero"),
    (TINY_V * 0.5, ck.FAIL, "wrong size"),                      # theta/2, or the quaternion's (x, y, z)
    (TINY_V * 2.0, ck.FAIL, "wrong size"),
    (TINY_V * 0.8, ck.FAIL, "wrong size"),
    (-TINY_V, ck.FAIL, "wrong direction"),
    (TINY_V[[1, 2, 0]] * np.array([1, -1, 1]), ck.FAIL, "wrong direction"),
    (np.array([1e-9, 0.0, 0.0]), ck.FAIL, "wrong direction"),
    (np.array([np.nan, 0.0, 0.0]), ck.FAIL, "not three finite numbers"),
    (np.array([1e-3, 0.0, 0.0]), ck.FAIL, "differs from R(q)"),
])
def test_tiny_rotation_rule(answer, status, words):
    v = ck.judge_rotvec(TINY_Q, answer, tiny=True)
    got = ck.PASS if v.ok and v.precise and not v.advice else (ck.ADVICE if v.ok else ck.FAIL)
    assert got == status, v
    assert words in (v.why or v.advice)


def test_tiny_rotation_direction_threshold():
    u = TINY_V / np.linalg.norm(TINY_V)
    k = np.cross(u, (1.0, 0.0, 0.0))
    k /= np.linalg.norm(k)
    for angle, ok in ((5e-3, True), (2e-2, False)):
        turned = Rotation.from_rotvec(k * angle).apply(TINY_V)
        assert ck.judge_rotvec(TINY_Q, turned, tiny=True).ok is ok


def test_tiny_zyx_zero_is_advice_and_half_fails():
    q = rotations.zyx_to_quat((1e-9, -2e-9, 3e-9))
    zero = ck.judge_zyx(q, (0.0, 0.0, 0.0), tiny=True)
    assert zero.ok and not zero.precise and "returned as zero" in zero.advice
    assert not ck.judge_zyx(q, (0.5e-9, -1e-9, 1.5e-9), tiny=True).ok
    assert ck.judge_zyx(q, (1e-9, -2e-9, 3e-9), tiny=True).ok


def test_acos_fails_w_negative_and_tiny_is_advice():
    checks = grade("quat2rodrigues", acos_rotvec, BY_NAME, OUT64)
    assert {ck.NEGATIVE_W, ck.SIGN} <= failing(checks) <= {ck.NEGATIVE_W, ck.SIGN, ck.HALF_TURN}
    assert "theta > pi" in checks[ck.NEGATIVE_W].diagnosis
    # 2 acos(w) of a 1e-9 rad rotation: w rounds to 1, the answer is zero: advice, not failure
    assert checks[ck.TINY].status == ck.ADVICE
    assert "tiny rotation returned as zero" in checks[ck.TINY].diagnosis
    assert checks[ck.RANDOM].status == ck.PASS


# ------------------------------------------------------------------------------------------
# causes, each in its own category and named
# ------------------------------------------------------------------------------------------
def test_textbook_asin_fails_at_gimbal_lock_only():
    checks = grade("quat2zyx", textbook_zyx)
    assert ck.GIMBAL in failing(checks)
    assert failing(checks) <= {ck.GIMBAL, ck.NEAR_GIMBAL}
    assert "asin" in checks[ck.GIMBAL].diagnosis


def test_degrees_named():
    checks = grade("quat2zyx", lambda q: np.degrees(scipy_zyx(q)))
    assert checks[ck.RANDOM].status == ck.FAIL
    assert "degrees" in checks[ck.RANDOM].diagnosis
    checks = grade("quat2rodrigues", lambda q: np.degrees(scipy_rotvec(q)))
    assert "degrees" in checks[ck.RANDOM].diagnosis
    assert checks[ck.TINY].status == ck.FAIL and "degrees" in checks[ck.TINY].diagnosis


def test_w_first_named_for_named_fields_only_when_it_explains_everything():
    for service, fn in (("quat2zyx", scipy_zyx), ("quat2rodrigues", scipy_rotvec)):
        def w_first(q, fn=fn):
            return fn(np.roll(q, -1))                   # (x, y, z, w) taken as (w, x, y, z)
        checks = grade(service, w_first)                # no layout: the order is a convention
        assert checks[ck.RANDOM].status == ck.FAIL
        assert "w-first" in checks[ck.RANDOM].diagnosis
        checks = grade(service, w_first, ARRAY, OUT64)
        assert "w-first" in checks[ck.RANDOM].diagnosis
        # fields named x, y, z, w: w-first only when it explains every failing answer of the
        # service (a node that unpacks the named fields in the wrong order) ...
        checks = grade(service, w_first, BY_NAME, OUT64)
        assert checks[ck.RANDOM].status == ck.FAIL
        assert "w-first" in checks[ck.RANDOM].diagnosis
        # ... never when some failing answers are something else
        rng = np.random.default_rng(7)

        def mostly_w_first(q, fn=fn):
            return fn(np.roll(q, -1)) if rng.uniform() < 0.7 else np.add(fn(q), 0.5)
        checks = grade(service, mostly_w_first, BY_NAME, OUT64)
        assert checks[ck.RANDOM].status == ck.FAIL
        assert all("w-first" not in c.diagnosis for c in checks.values())


@pytest.mark.parametrize("fn", [atan_ratio_zyx, asin_over_cos_zyx])
@pytest.mark.parametrize("request_layout", [BY_NAME, ARRAY])
def test_quadrant_lost_named_never_w_first(fn, request_layout):
    checks = grade("quat2zyx", fn, request_layout, OUT64)
    assert checks[ck.RANDOM].status == ck.FAIL
    assert "loses its quadrant" in checks[ck.RANDOM].diagnosis
    assert "atan2(r32, r33)" in checks[ck.RANDOM].diagnosis
    assert all("w-first" not in c.diagnosis for c in checks.values())
    assert all("w-first" not in f.note for c in checks.values() for f in c.failures)
    # the cases it gets wrong are those with |roll| or |yaw| > pi/2
    for f in checks[ck.RANDOM].failures:
        x, _, z = (float(v) for v in f.expected.strip("()").split(","))
        assert max(abs(x), abs(z)) > PI / 2


def test_xyz_decomposition_named():
    checks = grade("quat2zyx", xyz_zyx, BY_NAME, OUT64)
    assert checks[ck.RANDOM].status == ck.FAIL
    assert "X-Y-Z decomposition" in checks[ck.RANDOM].diagnosis


def test_zyx_order_and_inverse_named():
    checks = grade("quat2zyx", lambda q: scipy_zyx(q)[::-1], BY_NAME, OUT64)
    assert "(z, y, x)" in checks[ck.RANDOM].diagnosis
    checks = grade("quat2zyx", lambda q: scipy_zyx(np.array(q) * (-1, -1, -1, 1)), BY_NAME, OUT64)
    assert "inverse rotation" in checks[ck.RANDOM].diagnosis
    checks = grade("quat2rodrigues", lambda q: -np.array(scipy_rotvec(q)), BY_NAME, OUT64)
    assert "inverse rotation" in checks[ck.RANDOM].diagnosis


@pytest.mark.parametrize("fn, words", [
    (gibbs_rotvec, "the classical Rodrigues parameters tan(theta/2)·u, not the rotation vector theta·u"),
    (vector_part_rotvec, "the quaternion's (x, y, z) = sin(theta/2)·u, not the rotation vector theta·u"),
    (axis_rotvec, "the unit axis u alone (theta lost)"),
    (lambda q: np.array(scipy_rotvec(q)) / 2, "theta or theta/2 mixed up"),
    (lambda q: np.array(scipy_rotvec(q)) * 2, "theta or theta/2 mixed up"),
])
def test_rotation_vector_mistakes_named(fn, words):
    checks = grade("quat2rodrigues", fn, BY_NAME, OUT64)
    assert checks[ck.RANDOM].status == ck.FAIL
    assert checks[ck.RANDOM].diagnosis.startswith(words), checks[ck.RANDOM].diagnosis
    # for 1e-9 rad these are all half (or twice) the vector: wrong size, FAIL
    if fn is not axis_rotvec:
        assert checks[ck.TINY].status == ck.FAIL


def test_a_cause_needs_more_than_half_of_the_failing_cases():
    rng = np.random.default_rng(5)
    random_cases = [c for c in CASES if c.category == ck.RANDOM]
    for n_w_first, named in ((3, False), (len(random_cases) // 2, False), (len(random_cases) // 2 + 1, True)):
        ans = []
        for k, c in enumerate(random_cases):
            if k < n_w_first:
                ans.append(scipy_zyx(np.roll(c.value, -1)))
            else:
                ans.append(tuple(rng.uniform(-1.0, 1.0, 3)))     # wrong, explained by nothing
        check, = ck.grade_rotation_service("quat2zyx", "Q4", random_cases, ans, ARRAY, OUT64)
        assert check.status == ck.FAIL
        assert ("w-first" in check.diagnosis) is named, (n_w_first, check.diagnosis)


def test_non_unit_is_advice_and_separates_w_negative():
    def unnormalised(q):             # the answer scipy gives after normalising, times |q|
        return tuple(np.array(scipy_rotvec(q)) * np.linalg.norm(q))
    checks = grade("quat2rodrigues", unnormalised)
    assert checks[ck.NON_UNIT].status == ck.ADVICE
    assert checks[ck.RANDOM].status == ck.PASS
    # a node failing w < 0 fails only half the non-unit cases, and the summary says so
    checks = grade("quat2rodrigues", acos_rotvec, BY_NAME, OUT64)
    non_unit = checks[ck.NON_UNIT]
    assert non_unit.status == ck.ADVICE
    assert len(non_unit.failures) == 4 and "only inputs with w < 0 fail" in non_unit.summary


def test_no_answer_fails_and_keeps_going():
    ans = answers(scipy_zyx)
    ans[1] = "no answer within 2 s"
    checks = {c.name: c for c in ck.grade_rotation_service("quat2zyx", "Q4", CASES, ans)}
    assert checks[ck.RANDOM].status == ck.FAIL
    assert checks[ck.RANDOM].failures[0].answer == "no answer within 2 s"
    assert checks[ck.IDENTITY].status == ck.PASS


def test_nan_and_range():
    assert not ck.judge_zyx((0, 0, 0, 1), (float("nan"), 0, 0)).ok
    assert not ck.judge_zyx((0, 0, 0, 1), (2 * PI, 0, 0)).ok         # same matrix, outside the range
    assert not ck.judge_rotvec((0, 0, 0, 1), (2 * PI, 0, 0)).ok
    assert ck.judge_rotvec((1, 0, 0, 0), (-PI, 0, 0)).ok              # both signs at pi
    assert ck.judge_quat(np.eye(3).ravel(), (0, 0, 0, -1)).ok         # q and -q
    assert not ck.judge_quat(np.eye(3).ravel(), (0, 0, 0, 2)).ok      # not unit
    assert ck.causes_zyx((0, 0, 0, 1), (2 * PI, 0, 0))[0].startswith("the right rotation with angles outside")


def test_unknown_service():
    with pytest.raises(ValueError, match="unknown service 'quat2euler'"):
        ck.grade_rotation_service("quat2euler", "Q4", CASES, answers(scipy_zyx))


# ------------------------------------------------------------------------------------------
# rotmat2quat
# ------------------------------------------------------------------------------------------
ROWS = ck.map_layout([("r1", "std_msgs/Float64MultiArray"), ("r2", "std_msgs/Float64MultiArray"),
                      ("r3", "std_msgs/Float64MultiArray")], "matrix")
QUAT_OUT = ck.map_layout([("q", "geometry_msgs/Quaternion")], "quaternion")


@pytest.mark.parametrize("request_layout", [None, ROWS, ck.map_layout([("m", "float64[9]")], "matrix"),
                                            ck.map_layout([("R", "std_msgs/Float32MultiArray")], "matrix")])
def test_rotmat2quat_cases_by_scipy(request_layout):
    cases = ck.matrix_cases()
    ans = []
    for c in cases:
        value = request_layout.delivered(c.value) if request_layout is not None else c.value
        ans.append(tuple(rotation_from_matrix(np.reshape(value, (3, 3))).as_quat()))
    checks = ck.grade_rotation_service("rotmat2quat", "Q4", cases, ans, request_layout, QUAT_OUT)
    assert {c.status for c in checks} == {ck.PASS}, {c.name: c.summary for c in checks}
    neg = [tuple(-np.array(a)) for a in ans]
    assert {c.status for c in ck.grade_rotation_service("rotmat2quat", "Q4", cases, neg, request_layout,
                                                        QUAT_OUT)} == {ck.PASS}
    half = [c for c in cases if c.category == ck.HALF_TURN]
    assert half and all(abs(np.trace(np.reshape(c.value, (3, 3))) + 1) < 1e-6 for c in half)


def test_rotmat2quat_mistakes_named():
    cases = ck.matrix_cases()
    right = [rotation_from_matrix(np.reshape(c.value, (3, 3))).as_quat() for c in cases]
    out_array = ck.map_layout([("q", "float64[4]")], "quaternion")
    for ans, layout, words in (([tuple(np.roll(q, 1)) for q in right], out_array, "w-first"),
                               ([tuple(q * (-1, -1, -1, 1)) for q in right], QUAT_OUT, "inverse rotation"),
                               ([tuple(q * 2) for q in right], QUAT_OUT, "not normalised")):
        checks = {c.name: c for c in ck.grade_rotation_service("rotmat2quat", "Q4", cases, ans, ROWS, layout)}
        assert checks[ck.RANDOM].status == ck.FAIL
        assert words in checks[ck.RANDOM].diagnosis


# ------------------------------------------------------------------------------------------
# which service is which
# ------------------------------------------------------------------------------------------
QUAT_REQ = [("q", "geometry_msgs/Quaternion")]
XYZ_RES = [("x", "std_msgs/Float64"), ("y", "std_msgs/Float64"), ("z", "std_msgs/Float64")]


@pytest.mark.parametrize("name, srv_type, req, res, kind", [
    ("/quat2zyx", "cw1q4_srv/quat2zyx", QUAT_REQ, XYZ_RES, "quat2zyx"),
    ("/quat2rodrigues", "cw1q4_srv/quat2rodrigues", QUAT_REQ, XYZ_RES, "quat2rodrigues"),
    ("/rotmat2quat", "cw1q4_srv/rotmat2quat", [("R", "std_msgs/Float64MultiArray")], QUAT_REQ, "rotmat2quat"),
    # the older names
    ("/quatozyx", "cw1q4_srv/quat2zyx", QUAT_REQ, XYZ_RES, "quat2zyx"),
    ("/quattorodrigues", "cw1q4_srv/quat2rodrigues", QUAT_REQ, XYZ_RES, "quat2rodrigues"),
    ("/rotmattoquat", "cw1q4_srv/rotmat2quat",
     [("r1", "std_msgs/Float64MultiArray"), ("r2", "std_msgs/Float64MultiArray"),
      ("r3", "std_msgs/Float64MultiArray")], QUAT_REQ, "rotmat2quat"),
    # other words, told apart by the name, the type or the response's field names
    ("/to_euler", "mypkg/Convert", QUAT_REQ, [("v", "geometry_msgs/Vector3")], "quat2zyx"),
    ("/convert", "mypkg/QuatToRotVec", QUAT_REQ, [("v", "float64[3]")], "quat2rodrigues"),
    ("/axis_angle", "mypkg/Convert", QUAT_REQ, [("v", "float64[3]")], "quat2rodrigues"),
    ("/convert", "mypkg/Convert", QUAT_REQ, [("roll", "float64"), ("pitch", "float64"), ("yaw", "float64")],
     "quat2zyx"),
    ("/m2q", "mypkg/Convert", [("m", "float64[9]")], [("x", "float64"), ("y", "float64"), ("z", "float64"),
                                                       ("w", "float64")], "rotmat2quat"),
    ("/rotmat2quat", "mypkg/Convert", [("m", "float64[]")], [("q", "float64[]")], "rotmat2quat"),
    ("/quat2zyx", "mypkg/Convert", [("m", "float64[]")], [("q", "float64[]")], "quat2zyx"),
])
def test_classify_service(name, srv_type, req, res, kind):
    found = ck.classify_service(name, srv_type, req, res)
    assert found is not None and found[0] == kind
    assert found[1].size == (9 if kind == "rotmat2quat" else 4)
    assert found[2].size == (4 if kind == "rotmat2quat" else 3)


@pytest.mark.parametrize("name, srv_type, req, res", [
    ("/rosout/get_loggers", "roscpp/GetLoggers", [], [("loggers", "roscpp/Logger[]")]),
    ("/cw1q4_node/set_logger_level", "roscpp/SetLoggerLevel", [("logger", "string"), ("level", "string")], []),
    ("/reset", "std_srvs/Empty", [], []),
    ("/enable", "std_srvs/SetBool", [("data", "bool")], [("success", "bool"), ("message", "string")]),
    # a quaternion in and three numbers out, but nothing says which conversion: never a guess
    ("/convert", "mypkg/Convert", QUAT_REQ, XYZ_RES),
    # words of both conversions
    ("/zyx_and_rodrigues", "mypkg/Convert", QUAT_REQ, XYZ_RES),
    # float64[] in and out fits both shapes; the name says nothing
    ("/convert", "mypkg/Convert", [("a", "float64[]")], [("b", "float64[]")]),
])
def test_classify_unrelated_or_ambiguous_services(name, srv_type, req, res):
    assert ck.classify_service(name, srv_type, req, res) is None


# ------------------------------------------------------------------------------------------
# every failing category has a cause: what the answers are, when no usual mistake fits
# ------------------------------------------------------------------------------------------
MATRIX_CASES = ck.matrix_cases()


def scipy_quat(R):
    return rotation_from_matrix(np.reshape(R, (3, 3))).as_quat()


def grade_matrix(fn, response=QUAT_OUT):
    ans = [tuple(float(v) for v in fn(c.value)) for c in MATRIX_CASES]
    return {c.name: c for c in ck.grade_rotation_service("rotmat2quat", "Q4", MATRIX_CASES, ans, ROWS, response)}


def test_a_right_service_gets_no_cause():
    for checks in (grade("quat2zyx", rotations.quat_to_zyx, BY_NAME, OUT64), grade("quat2rodrigues", scipy_rotvec),
                   grade_matrix(scipy_quat)):
        assert {c.status for c in checks.values()} == {ck.PASS}
        assert [c.diagnosis for c in checks.values()] == [""] * len(checks)


def test_nan_at_the_identity_and_wrong_elsewhere_both_named():
    """rotmat2quat by angle and axis (the axis from the skew part over 2 sin(theta): 0/0 at the
    identity), returned (w, x, y, z) into fields read by name: no usual mistake fits."""
    def axis_angle_w_first(R):
        rot = rotation_from_matrix(np.reshape(R, (3, 3)))
        if rotation_magnitude(rot) == 0.0:
            return (float("nan"),) * 3 + (1.0,)
        return tuple(np.roll(rot.as_quat(), 1))
    checks = grade_matrix(axis_angle_w_first)
    assert checks[ck.IDENTITY].status == ck.FAIL
    assert checks[ck.IDENTITY].diagnosis == "NaN at the identity, where the axis is 0/0"
    assert checks[ck.IDENTITY].failures[0].note == checks[ck.IDENTITY].diagnosis
    for cat in (ck.RANDOM, ck.HALF_TURN, ck.TINY):
        assert checks[cat].status == ck.FAIL
        assert checks[cat].diagnosis == "the right quaternion in (w, x, y, z) order, where (x, y, z, w) is asked", cat


def test_known_causes_keep_winning_where_they_fit():
    conjugate = grade_matrix(lambda R: scipy_quat(R) * (-1, -1, -1, 1))
    assert conjugate[ck.RANDOM].diagnosis == ck.q4.QUAT_INVERSE
    # the describer alone says the same in its own words
    failing = [(c.value, tuple(scipy_quat(c.value) * (-1, -1, -1, 1)), "") for c in MATRIX_CASES
               if c.category == ck.RANDOM]
    words, notes = ck.describe_failures("rotmat2quat", failing)
    assert words == "the conjugate (-x, -y, -z, w): the inverse rotation, the matrix transposed"
    assert notes == [words] * len(failing)
    w_first = grade_matrix(lambda R: np.roll(scipy_quat(R), 1), ck.map_layout([("q", "float64[4]")], "quaternion"))
    assert w_first[ck.RANDOM].diagnosis == ck.q4.QUAT_W_FIRST
    assert grade("quat2rodrigues", gibbs_rotvec, BY_NAME, OUT64)[ck.RANDOM].diagnosis == ck.q4.GIBBS


def test_one_answer_whatever_the_input():
    checks = grade_matrix(lambda R: (0.0, 0.0, 0.0, 1.0))
    assert checks[ck.IDENTITY].status == ck.PASS                  # right there
    for cat in (ck.RANDOM, ck.HALF_TURN):
        assert checks[cat].diagnosis == "every answer is the same: (0, 0, 0, 1), whatever the input"


def test_signs_order_and_scale_described():
    flipped = grade("quat2zyx", lambda q: np.array(scipy_zyx(q)) * (1, -1, 1), BY_NAME, OUT64)
    assert flipped[ck.RANDOM].diagnosis == "the right numbers with the wrong sign of y: (x, -y, z)"
    swapped = grade("quat2rodrigues", lambda q: np.array(scipy_rotvec(q))[[1, 0, 2]], BY_NAME, OUT64)
    assert swapped[ck.RANDOM].diagnosis == "the right numbers in the order (y, x, z), where (x, y, z) is asked"
    scaled = grade("quat2rodrigues", lambda q: np.array(scipy_rotvec(q)) * 0.3, BY_NAME, OUT64)
    assert scaled[ck.RANDOM].diagnosis == "the right numbers times 0.3"


def test_right_angle_wrong_axis_and_right_axis_wrong_angle():
    turn = Rotation.from_rotvec([0.4, -0.2, 0.9])                 # a fixed turn of the axis

    def turned_axis(q):
        return tuple(turn.apply(scipy_rotvec(q)))

    def wrong_angle(q):
        v = np.array(scipy_rotvec(q))
        theta = np.linalg.norm(v)
        return tuple(v / theta * (theta * 0.5 + 0.4)) if theta else (0.0, 0.0, 0.0)
    assert grade("quat2rodrigues", turned_axis, BY_NAME, OUT64)[ck.RANDOM].diagnosis == \
        "the right angle but the wrong axis"
    assert grade("quat2rodrigues", wrong_angle, BY_NAME, OUT64)[ck.RANDOM].diagnosis == \
        "the right axis but the wrong angle"


def test_only_inputs_with_w_negative_fail_is_said():
    def wrong_for_w_negative(q):
        a = np.array(scipy_zyx(q))
        return a * (1, -1, 1) if q[3] < 0 else a
    checks = grade("quat2zyx", wrong_for_w_negative, BY_NAME, OUT64)
    assert failing(checks) == {ck.NEGATIVE_W, ck.SIGN}
    assert checks[ck.NEGATIVE_W].diagnosis == ("the right numbers with the wrong sign of y: (x, -y, z); "
                                               "only inputs with w < 0 fail")
    assert checks[ck.SIGN].diagnosis == ("the right numbers with the wrong sign of y: (x, -y, z); so q and -q "
                                         "get different answers; only inputs with w < 0 fail")


def test_no_answer_named_with_its_timeout_and_errors_with_their_text():
    hang = ["no answer within 2 s"] * 3 + ["not asked: 3 calls in a row got no answer"] * (len(CASES) - 3)
    checks = ck.grade_rotation_service("quat2zyx", "Q4", CASES, hang)
    assert {c.diagnosis for c in checks} == {"no answer within 2 s: the service hangs"}
    checks = ck.grade_rotation_service("quat2zyx", "Q4", CASES, ["no answer within 0.5 s"] * len(CASES))
    assert {c.diagnosis for c in checks} == {"no answer within 0.5 s: the service hangs"}
    errors = ["service error: service cannot process request: handler returned None"] * len(CASES)
    checks = ck.grade_rotation_service("quat2rodrigues", "Q4", CASES, errors)
    assert {c.diagnosis for c in checks} == {ck.SERVICE_ERROR_WORDS + ": service cannot process request: "
                                             "handler returned None"}


def test_answers_no_change_explains_get_an_example_in_numbers():
    rng = np.random.default_rng(3)
    ans = [tuple(rng.uniform(-1.0, 1.0, 3)) for _ in CASES]
    checks = {c.name: c for c in ck.grade_rotation_service("quat2rodrigues", "Q4", CASES, ans, BY_NAME, OUT64)}
    first = [i for i, c in enumerate(CASES) if c.category == ck.RANDOM][0]
    expected = ck.format_numbers(scipy_rotvec(CASES[first].value))
    assert checks[ck.RANDOM].diagnosis == (
        "answers that are no simple change of the right ones (order, signs, scale, the inverse, one answer for "
        "all): for q = %s the answer is %s, the right one %s" % (ck.format_numbers(CASES[first].value),
                                                             ck.format_numbers(ans[first]), expected))


def test_nan_at_half_turns_named():
    def nan_at_half_turns(R):
        rot = rotation_from_matrix(np.reshape(R, (3, 3)))
        return (float("nan"),) * 4 if rotation_magnitude(rot) > PI - 1e-8 else rot.as_quat()
    checks = grade_matrix(nan_at_half_turns)
    half = checks[ck.HALF_TURN]
    assert half.status == ck.FAIL and half.diagnosis.startswith("NaN at half turns (theta = pi)")
    assert "6 of 6" not in half.diagnosis and len(half.failures) == 6     # the pi - 1e-7 cases are right


@pytest.mark.parametrize("service, fn", [
    ("quat2zyx", textbook_zyx), ("quat2zyx", atan_ratio_zyx), ("quat2zyx", asin_over_cos_zyx), ("quat2zyx", xyz_zyx),
    ("quat2rodrigues", acos_rotvec), ("quat2rodrigues", gibbs_rotvec), ("quat2rodrigues", vector_part_rotvec),
    ("quat2rodrigues", axis_rotvec), ("quat2zyx", lambda q: (0.1, 0.2, 0.3)),
    ("quat2rodrigues", lambda q: np.array(scipy_rotvec(q)) ** 2),
])
def test_every_failing_category_has_a_cause(service, fn):
    for request in (BY_NAME, ARRAY):
        for c in grade(service, fn, request, OUT64).values():
            if c.failures:
                assert c.diagnosis, (c.name, c.summary)


def test_answers_of_the_wrong_size_described():
    rng = np.random.default_rng(4)
    ans = [tuple(rng.uniform(-1.0, 1.0, 2)) for _ in CASES]
    checks = {c.name: c for c in ck.grade_rotation_service("quat2zyx", "Q4", CASES, ans)}
    assert checks[ck.RANDOM].diagnosis == "2 numbers where 3 are asked"

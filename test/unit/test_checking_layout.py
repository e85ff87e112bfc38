"""Tests of cw1.checking.layout: which fields of a request or response hold the values checked,
and what their types imply (float32 rounding, range slack, whether the order is a convention)."""
import math

import numpy as np
import pytest

from cw1 import checking as ck


class Msg:
    """A stand-in for a genpy message: attributes only."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


F64 = "std_msgs/Float64MultiArray"
F32 = "std_msgs/Float32MultiArray"


@pytest.mark.parametrize("fields, role, kind, names", [
    ([("q", "geometry_msgs/Quaternion")], "quaternion", "message", ("q",)),
    ([("x", "float64"), ("y", "float64"), ("z", "float64"), ("w", "float64")], "quaternion", "scalars",
     ("x", "y", "z", "w")),
    ([("W", "float64"), ("X", "float64"), ("Y", "float64"), ("Z", "float64")], "quaternion", "scalars",
     ("X", "Y", "Z", "W")),
    ([("q", "float64[4]")], "quaternion", "array", ("q",)),
    ([("x", "std_msgs/Float64"), ("y", "std_msgs/Float64"), ("z", "std_msgs/Float64")], "zyx", "wrapped",
     ("x", "y", "z")),
    ([("x", "std_msgs/Float32"), ("y", "std_msgs/Float32"), ("z", "std_msgs/Float32")], "vector", "wrapped",
     ("x", "y", "z")),
    ([("yaw", "float64"), ("pitch", "float64"), ("roll", "float64")], "zyx", "scalars", ("roll", "pitch", "yaw")),
    ([("v", "geometry_msgs/Vector3"), ("ok", "bool")], "vector", "message", ("v",)),
    ([("p", "geometry_msgs/Point")], "vector", "message", ("p",)),
    ([("zyx", "float64[3]")], "zyx", "array", ("zyx",)),
    ([("zyx", "float32[3]")], "zyx", "array", ("zyx",)),
    ([("R", F64)], "matrix", "multiarray", ("R",)),
    ([("R", F32)], "matrix", "multiarray", ("R",)),
    ([("m", "float64[]")], "matrix", "array", ("m",)),
    ([("m", "float64[9]")], "matrix", "array", ("m",)),
    ([("r1", F64), ("r2", F64), ("r3", F64)], "matrix", "rows", ("r1", "r2", "r3")),
    ([("R1", "float64[3]"), ("R2", "float64[3]"), ("R3", "float64[3]")], "matrix", "rows", ("R1", "R2", "R3")),
    ([("row1", "float64[]"), ("Row2", "float32[]"), ("ROW3", F32)], "matrix", "rows", ("row1", "Row2", "ROW3")),
])
def test_layouts_mapped(fields, role, kind, names):
    layout = ck.map_layout(fields, role)
    assert (layout.kind, layout.names) == (kind, names)


@pytest.mark.parametrize("fields, role, seen", [
    ([("p", "geometry_msgs/Point")], "quaternion", "geometry_msgs/Point p"),
    ([("a", "geometry_msgs/Quaternion"), ("b", "geometry_msgs/Quaternion")], "quaternion", "2 candidate fields"),
    ([("x", "float64"), ("y", "float64"), ("z", "string")], "zyx", "mixed or unsupported"),
    ([("x", "float64"), ("y", "std_msgs/Float64"), ("z", "float64")], "zyx", "mixed or unsupported"),
    ([("angles", "float64[4]")], "zyx", "float64[4] angles"),
    ([("q1", "float64"), ("q2", "float64"), ("q3", "float64"), ("q4", "float64")], "quaternion", "float64 q1"),
    ([], "vector", "no fields"),
    # rows beside a 9-number array: which one holds the matrix?
    ([("r1", F64), ("r2", F64), ("r3", F64), ("m", "float64[9]")], "matrix", "cannot tell which one"),
    ([("r1", F64), ("r2", F64), ("r3", "string")], "matrix", "string r3"),
    ([("a", F64), ("b", F64)], "matrix", "2 candidate multiarrays"),
    ([("a", "float64[9]"), ("b", "float64[]")], "matrix", "2 candidate arrays"),
])
def test_unmappable_layouts_name_the_fields(fields, role, seen):
    with pytest.raises(ck.LayoutError, match="fields seen") as err:
        ck.map_layout(fields, role, "request of pkg/srv")
    assert seen in str(err.value)
    assert "request of pkg/srv" in str(err.value)


def test_unknown_role():
    with pytest.raises(ValueError, match="unknown role 'euler'"):
        ck.map_layout([("x", "float64")], "euler")


def test_layout_fill_and_read():
    req = Msg(q=Msg(x=0.0, y=0.0, z=0.0, w=0.0))
    ck.map_layout([("q", "geometry_msgs/Quaternion")], "quaternion").fill(req, (0.1, 0.2, 0.3, 0.4))
    assert (req.q.x, req.q.y, req.q.z, req.q.w) == (0.1, 0.2, 0.3, 0.4)
    req = Msg(x=0.0, y=0.0, z=0.0, w=0.0)
    ck.map_layout([("w", "float64"), ("x", "float64"), ("y", "float64"), ("z", "float64")],
                  "quaternion").fill(req, (1, 2, 3, 4))
    assert (req.x, req.y, req.z, req.w) == (1.0, 2.0, 3.0, 4.0)
    res = Msg(x=Msg(data=1.5), y=Msg(data=-2.0), z=Msg(data=0.25))
    assert ck.map_layout([("x", "std_msgs/Float64"), ("y", "std_msgs/Float64"), ("z", "std_msgs/Float64")],
                         "zyx").read(res) == (1.5, -2.0, 0.25)
    arr = ck.map_layout([("v", "float64[]")], "vector")
    assert arr.read(Msg(v=[1, 2, 3])) == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match="holds 2 numbers, expected 3"):
        arr.read(Msg(v=[1.0, 2.0]))
    with pytest.raises(ValueError, match="expected 3 values, got 4"):
        arr.fill(Msg(v=[]), (1, 2, 3, 4))
    with pytest.raises(ValueError, match="does not hold numbers"):
        arr.read(Msg(v=["a", "b", "c"]))


@pytest.mark.parametrize("fields", [[("R", F64)], [("m", "float64[9]")], [("m", "float64[]")]])
def test_matrix_in_one_field(fields):
    layout = ck.map_layout(fields, "matrix")
    name = fields[0][0]
    msg = Msg(**{name: Msg(data=[]) if layout.kind == "multiarray" else []})
    layout.fill(msg, range(9))
    held = getattr(msg, name).data if layout.kind == "multiarray" else getattr(msg, name)
    assert held == [float(v) for v in range(9)]
    assert layout.read(msg) == tuple(float(v) for v in range(9))


def test_matrix_as_three_rows():
    # the 2019-21 layout: std_msgs/Float64MultiArray r1, r2, r3 (and arrays, and mixed)
    layout = ck.map_layout([("r1", F64), ("r2", F64), ("r3", F64)], "matrix", "request of cw1q4_srv/rotmat2quat")
    req = Msg(r1=Msg(data=[]), r2=Msg(data=[]), r3=Msg(data=[]))
    layout.fill(req, range(9))
    assert (req.r1.data, req.r2.data, req.r3.data) == ([0.0, 1.0, 2.0], [3.0, 4.0, 5.0], [6.0, 7.0, 8.0])
    assert layout.read(req) == tuple(float(v) for v in range(9))
    assert layout.ordered and layout.dtype == "float64"
    mixed = ck.map_layout([("row1", "float64[3]"), ("row2", F64), ("row3", "float64[]")], "matrix")
    req = Msg(row1=[], row2=Msg(data=[]), row3=[])
    mixed.fill(req, range(9))
    assert (req.row1, req.row2.data, req.row3) == ([0.0, 1.0, 2.0], [3.0, 4.0, 5.0], [6.0, 7.0, 8.0])
    assert mixed.read(req) == tuple(float(v) for v in range(9))
    req.row2.data = [3.0, 4.0]
    with pytest.raises(ValueError, match="row row2 holds 2 numbers, expected 3"):
        mixed.read(req)


def test_float32_fields():
    f32 = ck.map_layout([("x", "std_msgs/Float32"), ("y", "std_msgs/Float32"), ("z", "std_msgs/Float32")], "zyx")
    f64 = ck.map_layout([("x", "std_msgs/Float64"), ("y", "std_msgs/Float64"), ("z", "std_msgs/Float64")], "zyx")
    assert (f32.dtype, f64.dtype) == ("float32", "float64")
    for fields in ([("q", "float32[4]")], [("q", F32)], [("x", "float32"), ("y", "float32"), ("z", "float32"),
                                                          ("w", "float32")]):
        assert ck.map_layout(fields, "quaternion").dtype == "float32"
    assert ck.map_layout([("q", "geometry_msgs/Quaternion")], "quaternion").dtype == "float64"
    # slack: two float32 ulps at pi, more than float32 rounds pi by; float64 keeps 1e-9
    assert f64.range_slack == 1e-9
    rounding = abs(float(np.float32(math.pi)) - math.pi)
    assert 4.0 * rounding < f32.range_slack == pytest.approx(2 * 2.0 ** -22, rel=1e-12)
    assert f32.range_slack == pytest.approx(4.8e-7, rel=0.01)
    assert (f64.precision_tol, f32.precision_tol) == (ck.PRECISION_TOL, ck.ROT_TOL)
    # delivered: what the node receives
    values = (0.1, math.pi, 1e-9)
    assert f32.delivered(values) == tuple(float(np.float32(v)) for v in values)
    assert f32.delivered(values) != values
    assert f64.delivered(values) == values
    with pytest.raises(ValueError, match="expected 3 values, got 2"):
        f64.delivered((1.0, 2.0))


def test_mixed_float_scalars_round_only_float32_fields():
    layout = ck.map_layout([("x", "float64"), ("y", "float32"), ("z", "float64"), ("w", "float64")], "quaternion")
    assert layout.dtype == "float32"
    assert layout.delivered((0.1, 0.1, 0.1, 0.1)) == (0.1, float(np.float32(0.1)), 0.1, 0.1)


@pytest.mark.parametrize("fields, role, ordered", [
    ([("q", "geometry_msgs/Quaternion")], "quaternion", False),
    ([("x", "float64"), ("y", "float64"), ("z", "float64"), ("w", "float64")], "quaternion", False),
    ([("x", "std_msgs/Float64"), ("y", "std_msgs/Float64"), ("z", "std_msgs/Float64")], "zyx", False),
    ([("q", "float64[4]")], "quaternion", True),
    ([("q", "float64[]")], "quaternion", True),
    ([("q", F64)], "quaternion", True),
    ([("r1", F64), ("r2", F64), ("r3", F64)], "matrix", True),
])
def test_ordered_only_when_the_order_is_a_convention(fields, role, ordered):
    assert ck.map_layout(fields, role).ordered is ordered

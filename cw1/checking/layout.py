"""Field layouts of service requests and responses: which fields hold the values checked.

:func:`map_layout` maps the fields of any service request or response (a list of ``(name, type)``
as in a genpy class's ``__slots__`` / ``_slot_types``) to the values checked, or raises
:class:`LayoutError` naming the fields it saw.  The :class:`Layout` it returns fills or reads
message objects by attribute access only (no ROS import), and says what the field types imply
for grading:

* :attr:`Layout.dtype` -- ``"float32"`` when the values sit in float32 fields, else
  ``"float64"``;
* :meth:`Layout.delivered` -- the values as the node receives them (float32 fields round them);
* :attr:`Layout.range_slack` and :attr:`Layout.precision_tol` -- how far past the angle ranges
  an answer may round, and the error below which it counts as precise (a float32 answer right to
  float32 is never precision advice);
* :attr:`Layout.ordered` -- whether the order of the values is a convention (an array) rather
  than fixed by the field names (x, y, z, w; a geometry_msgs message): only then can a node have
  read a quaternion in the wrong order.
"""
from __future__ import annotations

from typing import Optional, Sequence, Tuple

import numpy as np

from .tolerances import FLOAT32_RANGE_SLACK, FLOAT64_RANGE_SLACK, PRECISION_TOL, ROT_TOL

__all__ = ["LayoutError", "Layout", "map_layout"]


class LayoutError(ValueError):
    """A request or response whose fields cannot be mapped to the values checked."""


_FLOAT_TYPES = ("float64", "float32")
_WRAPPED = ("std_msgs/Float64", "std_msgs/Float32")
_MULTI = ("std_msgs/Float64MultiArray", "std_msgs/Float32MultiArray")
_FLOAT32_TYPES = ("float32", "std_msgs/Float32", "std_msgs/Float32MultiArray")
_QUAT = "geometry_msgs/Quaternion"
_VEC_TYPES = ("geometry_msgs/Vector3", "geometry_msgs/Point")

# What is being mapped: (number of values, names of the values in order, message types holding
# them as x, y, z(, w), alternative scalar names).
_ROLES = {
    "quaternion": (4, ("x", "y", "z", "w"), (_QUAT,), (("qx", "qy", "qz", "qw"),)),
    "zyx": (3, ("x", "y", "z"), _VEC_TYPES, (("roll", "pitch", "yaw"),)),
    "vector": (3, ("x", "y", "z"), _VEC_TYPES, (("rx", "ry", "rz"),)),
    "matrix": (9, tuple("r%d%d" % (i, j) for i in (1, 2, 3) for j in (1, 2, 3)), (), ()),
}
_ROLE_WORDS = {
    "quaternion": "a quaternion (x, y, z, w)",
    "zyx": "three Z-Y-X angles (x, y, z)",
    "vector": "a rotation vector (x, y, z)",
    "matrix": "a rotation matrix (9 numbers, row-major)",
}
# Names of the three row fields of a matrix given row by row (compared in lower case).
_ROW_NAMES = (("r1", "r2", "r3"), ("row1", "row2", "row3"), ("row_1", "row_2", "row_3"))


def _describe_fields(fields) -> str:
    return ", ".join("%s %s" % (t, n) for n, t in fields) or "no fields"


def _array_types(size):
    """Field types of a float array holding ``size`` numbers: float64[size], float64[] (and float32)."""
    return tuple("%s[%d]" % (f, size) for f in _FLOAT_TYPES) + tuple("%s[]" % f for f in _FLOAT_TYPES)


class Layout:
    """Where the values of one role sit in a message.

    kind: "message" (one sub-message with x, y, z(, w)), "scalars" (float fields), "wrapped"
    (std_msgs/Float64 or Float32 fields, value in .data), "array" (a float array field),
    "multiarray" (std_msgs/Float64MultiArray or Float32MultiArray, values in .data) or "rows"
    (a matrix as three row fields, each a float array or a multiarray, three numbers each).
    names: the field name(s), in value order (rows: r1, r2, r3).  size: how many numbers.
    text: the fields as the report names them.  dtypes: per value "float64" or "float32" (the
    type of the field holding it); row_kinds: for "rows", per row "array" or "multiarray".
    """

    def __init__(self, kind: str, names: Tuple[str, ...], size: int, text: str,
                 dtypes: Optional[Sequence[str]] = None, row_kinds: Tuple[str, ...] = ()):
        self.kind = kind
        self.names = tuple(names)
        self.size = size
        self.text = text
        self.dtypes = tuple(dtypes) if dtypes is not None else ("float64",) * size
        if len(self.dtypes) != size:
            raise ValueError("dtypes: expected %d entries, got %d" % (size, len(self.dtypes)))
        self.row_kinds = tuple(row_kinds)

    def __repr__(self):
        return "Layout(%s)" % self.text

    # ---- what the field types imply ------------------------------------------------------
    @property
    def dtype(self) -> str:
        """"float32" when (any of) the values sit in float32 fields, else "float64"."""
        return "float32" if "float32" in self.dtypes else "float64"

    @property
    def ordered(self) -> bool:
        """True when the order of the values is a convention (an array, a multiarray, rows);
        False when the field names fix their meaning (x, y, z, w; a geometry_msgs message)."""
        return self.kind in ("array", "multiarray", "rows")

    @property
    def range_slack(self) -> float:
        """Rounding allowed beyond the angle ranges [rad]: FLOAT64_RANGE_SLACK (1e-9), or
        FLOAT32_RANGE_SLACK (two float32 ulps at pi, about 4.8e-7) for float32 fields."""
        return FLOAT32_RANGE_SLACK if self.dtype == "float32" else FLOAT64_RANGE_SLACK

    @property
    def precision_tol(self) -> float:
        """Error below which a right answer counts as precise: cw1.checking.PRECISION_TOL for
        float64 fields, cw1.checking.ROT_TOL for float32 ones (an answer right to float32 is
        never precision advice)."""
        return ROT_TOL if self.dtype == "float32" else PRECISION_TOL

    def delivered(self, values) -> Tuple[float, ...]:
        """The values as the node receives them: each value in a float32 field rounded through
        numpy.float32, the others unchanged (as Python floats)."""
        values = [float(v) for v in values]
        if len(values) != self.size:
            raise ValueError("expected %d values, got %d" % (self.size, len(values)))
        return tuple(float(np.float32(v)) if t == "float32" else v for v, t in zip(values, self.dtypes))

    # ---- messages ------------------------------------------------------------------------
    def fill(self, msg, values) -> None:
        """Write the values into a message object (a genpy request) by attribute access."""
        values = [float(v) for v in values]
        if len(values) != self.size:
            raise ValueError("expected %d values, got %d" % (self.size, len(values)))
        if self.kind == "message":
            sub = getattr(msg, self.names[0])
            for name, v in zip("xyzw", values):
                setattr(sub, name, v)
        elif self.kind == "scalars":
            for name, v in zip(self.names, values):
                setattr(msg, name, v)
        elif self.kind == "wrapped":
            for name, v in zip(self.names, values):
                getattr(msg, name).data = v
        elif self.kind == "array":
            setattr(msg, self.names[0], values)
        elif self.kind == "rows":
            for k, (name, rk) in enumerate(zip(self.names, self.row_kinds)):
                row = values[3 * k:3 * k + 3]
                if rk == "multiarray":
                    getattr(msg, name).data = row
                else:
                    setattr(msg, name, row)
        else:
            getattr(msg, self.names[0]).data = values

    def read(self, msg) -> Tuple[float, ...]:
        """The values of a message object (a genpy response), in value order (a matrix
        row-major); ValueError if they are not ``size`` numbers."""
        if self.kind == "message":
            sub = getattr(msg, self.names[0])
            raw = [getattr(sub, name) for name in "xyzw"[:self.size]]
        elif self.kind == "scalars":
            raw = [getattr(msg, name) for name in self.names]
        elif self.kind == "wrapped":
            raw = [getattr(msg, name).data for name in self.names]
        elif self.kind == "array":
            raw = list(getattr(msg, self.names[0]))
        elif self.kind == "rows":
            raw = []
            for name, rk in zip(self.names, self.row_kinds):
                row = list(getattr(msg, name).data if rk == "multiarray" else getattr(msg, name))
                if len(row) != 3:
                    raise ValueError("%s: row %s holds %d numbers, expected 3" % (self.text, name, len(row)))
                raw.extend(row)
        else:
            raw = list(getattr(msg, self.names[0]).data)
        if len(raw) != self.size:
            raise ValueError("%s holds %d numbers, expected %d" % (self.text, len(raw), self.size))
        try:
            return tuple(float(v) for v in raw)
        except (TypeError, ValueError):
            raise ValueError("%s does not hold numbers: %r" % (self.text, raw)) from None


def _dtype_of(field_type: str) -> str:
    base = field_type.split("[")[0]
    return "float32" if base in _FLOAT32_TYPES else "float64"


def map_layout(fields: Sequence[Tuple[str, str]], role: str, where: str = "message") -> Layout:
    """Map the fields of a request or response to the values of ``role``.

    fields: ``(name, type)`` pairs, e.g. ``zip(cls.__slots__, cls._slot_types)``.
    role: "quaternion" (x, y, z, w), "zyx" or "vector" (x, y, z), "matrix" (9, row-major).
    Accepted (first match wins; fields of other types are ignored):

    1. one geometry_msgs/Quaternion (quaternion) or Vector3 / Point (zyx, vector);
    2. float64 or float32 fields named x, y, z(, w) (also qx..qw, roll/pitch/yaw for zyx,
       rx..rz for vector, r11..r33 for a matrix; names compared case-insensitively);
    3. std_msgs/Float64 or std_msgs/Float32 fields with those names;
    4. matrix only: three row fields r1, r2, r3 (also row1..row3, row_1..row_3; any case), each a
       std_msgs/Float64MultiArray or Float32MultiArray or a float64[3] / float64[] (float32)
       array, read row by row (kind "rows");
    5. one float64[N] or float64[] array (or float32);
    6. one std_msgs/Float64MultiArray (or Float32MultiArray).

    Raises LayoutError listing the fields seen when none fits, or when more than one candidate
    fits and nothing tells them apart (two quaternions, row fields beside a 9-number array, two
    arrays): never a guess.
    """
    fields = [(str(n), str(t)) for n, t in fields]
    if role not in _ROLES:
        raise ValueError("unknown role %r" % role)
    size, names, msg_types, alternatives = _ROLES[role]
    lower = {n.lower(): n for n, _ in fields}
    types = dict(fields)

    def fail(why):
        return LayoutError("cannot map the %s to %s: %s (fields seen: %s)"
                           % (where, _ROLE_WORDS[role], why, _describe_fields(fields)))

    # 1. one sub-message holding x, y, z(, w)
    subs = [n for n, t in fields if t in msg_types]
    if len(subs) == 1:
        return Layout("message", (subs[0],), size, "%s %s" % (types[subs[0]], subs[0]))
    if len(subs) > 1:
        raise fail("%d candidate fields (%s), cannot tell which one" % (len(subs), ", ".join(subs)))
    # 2./3. named scalars, plain or std_msgs/Float64 / Float32
    for wanted in (names,) + alternatives:
        if all(w in lower for w in wanted):
            actual = tuple(lower[w] for w in wanted)
            kinds = {types[a] for a in actual}
            dtypes = [_dtype_of(types[a]) for a in actual]
            if kinds <= set(_FLOAT_TYPES):
                return Layout("scalars", actual, size, "%s %s" % ("/".join(sorted(kinds)), ", ".join(actual)),
                              dtypes)
            if kinds <= set(_WRAPPED):
                return Layout("wrapped", actual, size, "%s %s" % ("/".join(sorted(kinds)), ", ".join(actual)),
                              dtypes)
            raise fail("fields %s have mixed or unsupported types" % ", ".join(actual))
    arrays = [n for n, t in fields if t in _array_types(size)]
    multi = [n for n, t in fields if t in _MULTI]
    # 4. a matrix as three rows
    if role == "matrix":
        row_types = _array_types(3) + _MULTI
        for wanted in _ROW_NAMES:
            if not all(w in lower for w in wanted):
                continue
            actual = tuple(lower[w] for w in wanted)
            bad = [a for a in actual if types[a] not in row_types]
            if bad:
                raise fail("row fields %s: %s is not a float array or a multiarray"
                           % (", ".join(actual), ", ".join("%s %s" % (types[a], a) for a in bad)))
            others = [n for n in arrays + multi if n not in actual]
            if others:
                raise fail("row fields %s and %s, cannot tell which one holds the matrix"
                           % (", ".join(actual), ", ".join(others)))
            row_kinds = tuple("multiarray" if types[a] in _MULTI else "array" for a in actual)
            dtypes = [_dtype_of(types[a]) for a in actual for _ in range(3)]
            text = "rows %s" % ", ".join("%s %s" % (types[a], a) for a in actual)
            return Layout("rows", actual, size, text, dtypes, row_kinds)
    # 5. one array
    if len(arrays) == 1:
        a = arrays[0]
        return Layout("array", (a,), size, "%s %s" % (types[a], a), [_dtype_of(types[a])] * size)
    if len(arrays) > 1:
        raise fail("%d candidate arrays (%s), cannot tell which one" % (len(arrays), ", ".join(arrays)))
    # 6. one multiarray
    if len(multi) == 1:
        m = multi[0]
        return Layout("multiarray", (m,), size, "%s %s" % (types[m], m), [_dtype_of(types[m])] * size)
    if len(multi) > 1:
        raise fail("%d candidate multiarrays (%s), cannot tell which one" % (len(multi), ", ".join(multi)))
    raise fail("no field or set of fields fits")

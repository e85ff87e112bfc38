"""Field layouts of service requests and responses: which fields hold the values checked.

:func:`map_layout` maps the fields of any service request or response (a list of ``(name, type)``
as in a genpy class's ``__slots__`` / ``_slot_types``) to the values checked, or raises
:class:`LayoutError` naming the fields it saw.  The :class:`Layout` it returns fills or reads
message objects by attribute access only (no ROS import).
"""
from __future__ import annotations

from typing import Sequence, Tuple

__all__ = ["LayoutError", "Layout", "map_layout"]


class LayoutError(ValueError):
    """A request or response whose fields cannot be mapped to the values checked."""


_FLOAT_TYPES = ("float64", "float32")
_WRAPPED = "std_msgs/Float64"
_MULTI = "std_msgs/Float64MultiArray"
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


def _describe_fields(fields) -> str:
    return ", ".join("%s %s" % (t, n) for n, t in fields) or "no fields"


class Layout:
    """Where the values of one role sit in a message.

    kind: "message" (one sub-message with x, y, z(, w)), "scalars" (float fields), "wrapped"
    (std_msgs/Float64 fields, value in .data), "array" (a float array field) or "multiarray"
    (std_msgs/Float64MultiArray, values in .data).  names: the field name(s), in value order.
    """

    def __init__(self, kind: str, names: Tuple[str, ...], size: int, text: str):
        self.kind = kind
        self.names = names
        self.size = size
        self.text = text

    def __repr__(self):
        return "Layout(%s)" % self.text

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
        else:
            getattr(msg, self.names[0]).data = values

    def read(self, msg) -> Tuple[float, ...]:
        """The values of a message object (a genpy response); ValueError if they are not
        ``size`` numbers."""
        if self.kind == "message":
            sub = getattr(msg, self.names[0])
            raw = [getattr(sub, name) for name in "xyzw"[:self.size]]
        elif self.kind == "scalars":
            raw = [getattr(msg, name) for name in self.names]
        elif self.kind == "wrapped":
            raw = [getattr(msg, name).data for name in self.names]
        elif self.kind == "array":
            raw = list(getattr(msg, self.names[0]))
        else:
            raw = list(getattr(msg, self.names[0]).data)
        if len(raw) != self.size:
            raise ValueError("%s holds %d numbers, expected %d" % (self.text, len(raw), self.size))
        try:
            return tuple(float(v) for v in raw)
        except (TypeError, ValueError):
            raise ValueError("%s does not hold numbers: %r" % (self.text, raw)) from None


def map_layout(fields: Sequence[Tuple[str, str]], role: str, where: str = "message") -> Layout:
    """Map the fields of a request or response to the values of ``role``.

    fields: ``(name, type)`` pairs, e.g. ``zip(cls.__slots__, cls._slot_types)``.
    role: "quaternion" (x, y, z, w), "zyx" or "vector" (x, y, z), "matrix" (9, row-major).
    Accepted (first match wins; fields of other types are ignored):
      one geometry_msgs/Quaternion (quaternion) or Vector3 / Point (zyx, vector), preferring a
      single one when several; float64 (or float32) fields named x, y, z(, w) (also qx..qw,
      roll/pitch/yaw for zyx, rx..rz for vector, r11..r33 for a matrix); std_msgs/Float64 fields
      with those names; one float64[N] or float64[] array; one std_msgs/Float64MultiArray.
    Raises LayoutError listing the fields seen when none (or more than one) fits: never a guess.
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
    # 2./3. named scalars, plain or std_msgs/Float64
    for wanted in (names,) + alternatives:
        if all(w in lower for w in wanted):
            actual = tuple(lower[w] for w in wanted)
            kinds = {types[a] for a in actual}
            if kinds <= set(_FLOAT_TYPES):
                return Layout("scalars", actual, size, "%s %s" % ("/".join(sorted(kinds)), ", ".join(actual)))
            if kinds == {_WRAPPED}:
                return Layout("wrapped", actual, size, "%s %s" % (_WRAPPED, ", ".join(actual)))
            raise fail("fields %s have mixed or unsupported types" % ", ".join(actual))
    # 4. one array
    arrays = [n for n, t in fields
              if t in tuple("%s[%d]" % (f, size) for f in _FLOAT_TYPES) + tuple("%s[]" % f for f in _FLOAT_TYPES)]
    if len(arrays) == 1:
        return Layout("array", (arrays[0],), size, "%s %s" % (types[arrays[0]], arrays[0]))
    if len(arrays) > 1:
        raise fail("%d candidate arrays (%s), cannot tell which one" % (len(arrays), ", ".join(arrays)))
    multi = [n for n, t in fields if t == _MULTI]
    if len(multi) == 1:
        return Layout("multiarray", (multi[0],), size, "%s %s" % (_MULTI, multi[0]))
    raise fail("no field or set of fields fits")


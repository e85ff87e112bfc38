"""The same DH table with the same mistakes: the kinematics of a cohort compared (no ROS).

The checker's ``--json`` result has, for each Q5 part (``q5b``, ``q5d``) whose frames it could
read, ``"table"``: the DH table the student's node implements, read off its frames, and its
``"differences"`` from the reference: ``[{"row", "param", "student", "reference", "words"}]``.
Older results have no ``"table"``; such a part is left out.

A *mistake* is one difference, compared by (part, row, param, the student's value rounded to
:data:`DIGITS` decimals: metres and radians).  Two submissions implement the same table with
the same mistakes when, for one part, their sets of mistakes are equal and not empty (a right
table has no mistakes and is never "the same mistakes").  :func:`same_tables` groups them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

__all__ = ["DIGITS", "Q5_PARTS", "Mistake", "Group", "value_key", "mistakes_of", "same_tables", "shared"]

#: Decimals the student's value is rounded to before two mistakes are compared.
DIGITS = 3
Q5_PARTS = ("q5b", "q5d")


@dataclass(frozen=True)
class Mistake:
    """One difference of a student's table: part, row (1..5), param (``a``, ``alpha``, ``d``,
    ``theta``, ``sign``, ...), the student's value as compared (:func:`value_key`); words: the
    checker's sentence for it (not compared)."""

    part: str
    row: object
    param: str
    value: object
    words: str = ""

    @property
    def key(self) -> Tuple[str, object, str, object]:
        return (self.part, self.row, self.param, self.value)


@dataclass(frozen=True)
class Group:
    """Submissions (keys, sorted) whose ``part`` table has the same, non-empty, mistakes."""

    part: str
    keys: Tuple[str, ...]
    mistakes: Tuple[Mistake, ...]


def value_key(value) -> object:
    """A value as compared: a finite number rounded to DIGITS decimals (-0 as 0), "nan"/"inf",
    a string stripped, a list as a tuple of these, anything else its repr."""
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, (int, float)):
        v = float(value)
        if not math.isfinite(v):
            return repr(v)
        return round(v, DIGITS) + 0.0
    if isinstance(value, str):
        return value.strip()
    if isinstance(value, (list, tuple)):
        return tuple(value_key(v) for v in value)
    return repr(value)


def mistakes_of(parts: Dict[str, dict]) -> Dict[str, Tuple[Mistake, ...]]:
    """{part: mistakes, sorted} of a checker result's parts ({part key: part entry}), for the
    Q5 parts that have a readable ``table``; a part without one is absent."""
    out = {}
    for part in Q5_PARTS:
        entry = parts.get(part)
        table = entry.get("table") if isinstance(entry, dict) else None
        diffs = table.get("differences") if isinstance(table, dict) else None
        if not isinstance(diffs, list):
            continue
        found = {}
        for d in diffs:
            if not isinstance(d, dict) or "param" not in d:
                continue
            row = d.get("row")
            row = row if isinstance(row, int) and not isinstance(row, bool) else value_key(row)
            m = Mistake(part, row, str(d.get("param")), value_key(d.get("student")),
                        str(d.get("words") or ""))
            found.setdefault(m.key, m)
        out[part] = tuple(found[k] for k in sorted(found, key=repr))
    return out


def same_tables(by_key: Dict[str, Dict[str, Tuple[Mistake, ...]]]) -> List[Group]:
    """The groups of two or more submissions with the same non-empty mistakes in one part,
    smallest group first (a mistake few share says more), then the most mistakes, then by part."""
    buckets: Dict[Tuple[str, tuple], List[str]] = {}
    first: Dict[Tuple[str, tuple], Tuple[Mistake, ...]] = {}
    for key in sorted(by_key):
        for part, mistakes in by_key[key].items():
            if not mistakes:
                continue
            sig = (part, tuple(m.key for m in mistakes))
            buckets.setdefault(sig, []).append(key)
            first.setdefault(sig, mistakes)
    groups = [Group(sig[0], tuple(keys), first[sig]) for sig, keys in buckets.items() if len(keys) >= 2]
    groups.sort(key=lambda g: (len(g.keys), -len(g.mistakes), g.part, g.keys))
    return groups


def shared(a: Optional[Dict[str, Tuple[Mistake, ...]]], b: Optional[Dict[str, Tuple[Mistake, ...]]]
           ) -> List[Mistake]:
    """The mistakes two submissions share (any part), in a's order."""
    if not a or not b:
        return []
    theirs = {m.key for ms in b.values() for m in ms}
    return [m for part in sorted(a) for m in a[part] if m.key in theirs]

"""Results of a check: statuses, one failing case, one check (pure Python, no ROS)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List

import numpy as np

__all__ = ["PASS", "FAIL", "ADVICE", "ERROR", "Failure", "Check", "format_numbers"]

PASS, FAIL, ADVICE, ERROR = "PASS", "FAIL", "ADVICE", "ERROR"


def format_numbers(values, digits=6) -> str:
    """'(0.5, -1, nan)': plain numbers for people to read (never a numpy repr)."""
    if isinstance(values, str):
        return values
    out = []
    for v in np.ravel(np.asarray(values, dtype=float)).tolist():
        out.append("%.*g" % (digits, v) if math.isfinite(v) else str(v))
    return "(" + ", ".join(out) + ")"


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------
@dataclass
class Failure:
    """One failing case: what was sent, what came back, what was expected, by how much."""

    label: str
    given: str
    answer: str
    expected: str
    error: str
    note: str = ""


@dataclass
class Check:
    """One check (one JUnit test case).

    part: what is checked ("Q4 quat2zyx", "Q5b arm5b_link_{i}", ...); name: the category;
    status: PASS, FAIL, ADVICE (a recommendation not met, not a failure) or ERROR (could not be
    checked); summary: one line; failures: the failing cases; diagnosis: the mistake the answers
    match, if any ("" otherwise); details: further lines (per-frame worst errors, ...).
    """

    part: str
    name: str
    status: str
    summary: str
    failures: List[Failure] = field(default_factory=list)
    diagnosis: str = ""
    details: List[str] = field(default_factory=list)
    cases: int = 0


"""Results of a check: statuses, one failing case, one check, one part (pure Python, no ROS).

A check run grades *parts* (:data:`PARTS`): the three rotation services of Q4 and the two frame
sets of Q5.  Each part holds its checks (:class:`Check`, one JUnit test case each) and has a
verdict (:attr:`PartResult.verdict`): ``pass`` when no check failed or errored, ``fail``
otherwise, ``missing`` when the part was expected and not found.  :meth:`PartResult.to_json`
gives the part in the checker's ``--json`` result (docs/checking.md, "Machine-readable result").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

__all__ = ["PASS", "FAIL", "ADVICE", "ERROR", "PARTS", "PART_LABELS", "Failure", "Check", "PartResult",
           "format_numbers"]

PASS, FAIL, ADVICE, ERROR = "PASS", "FAIL", "ADVICE", "ERROR"

#: The parts a submission is graded on, in report order (the keys of the --json result).
PARTS = ("q4_zyx", "q4_rodrigues", "q4_rotmat", "q5b", "q5d")
#: How the report names each part.
PART_LABELS = {"q4_zyx": "Q4 quat2zyx", "q4_rodrigues": "Q4 quat2rodrigues", "q4_rotmat": "Q4 rotmat2quat",
               "q5b": "Q5b", "q5d": "Q5d"}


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



@dataclass
class PartResult:
    """One part of the submission and its checks.

    key: one of :data:`PARTS`; expected: the part was asked for (an option, or a started node
    that answers it); names: the service or frame names found ([] when not found); checks: its
    checks in report order; why_missing: when expected and not found, why (a process's first
    error, or what was looked for); table: for a Q5 part with frames, the DH table the node
    implements beside the nearest reference and their differences, a plain dict
    {"student": [row, ...], "reference": [row, ...], "differences": [{"row", "param", "student",
    "reference", "words"}, ...]}, rows {"row", "joint", "sign", "form", "a", "alpha", "d",
    "theta", "residual": {"position", "angle"}, "scale"} (:func:`cw1.checking.diagnose.table_json`,
    docs/checking.md "Machine-readable result"); None otherwise; frames: for a Q5 part with
    frames, the frames the node sent at home and at its worst reading beside the reference's
    (:func:`cw1.checking.arm_frames.frames_json`), None otherwise.
    """

    key: str
    expected: bool = False
    names: List[str] = field(default_factory=list)
    checks: List[Check] = field(default_factory=list)
    why_missing: str = ""
    table: Optional[Dict] = None
    frames: Optional[Dict] = None

    @property
    def label(self) -> str:
        return PART_LABELS.get(self.key, self.key)

    @property
    def found(self) -> bool:
        return bool(self.names)

    @property
    def verdict(self) -> str:
        """"missing" (expected, not found), "fail" (a check failed or errored) or "pass"."""
        if self.expected and not self.found:
            return "missing"
        if any(c.status in (FAIL, ERROR) for c in self.checks):
            return "fail"
        return "pass"

    def to_json(self) -> Dict:
        """{"part", "verdict", "names", "checks": [{"name", "status", "detail", "cause"}]}
        (statuses in lower case), and "table" and "frames" (see the class doc) for a Q5 part
        that has them."""
        out = {"part": self.key, "verdict": self.verdict, "names": list(self.names),
               "checks": [{"name": c.name, "status": c.status.lower(), "detail": c.summary,
                           "cause": c.diagnosis} for c in self.checks]}
        if self.table is not None and self.key in ("q5b", "q5d"):
            out["table"] = self.table
        if self.frames is not None and self.key in ("q5b", "q5d"):
            out["frames"] = self.frames
        return out


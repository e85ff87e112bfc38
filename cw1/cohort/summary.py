"""The statistics of a graded cohort (no ROS): marks, statuses, pass rates, the common causes.

:func:`summarise` gives a :class:`Summary`: how many students of each status, the totals and
their histogram (ten bins over the rubric's total), the pass rate of every check (students whose
check passed / students whose result has it; advice, which is no failure, counted apart), the
most common named causes of failures (the ``cause`` of failed and errored checks and the builds'
first errors, each counted once per student, with a trailing ``(file line N)`` dropped so that one
mistake on different lines is one cause) and, apart from them, the most common causes of advice.

:func:`main_cause` is the one cause a gradebook row shows for a part.
"""
from __future__ import annotations

import re
import statistics
from collections import Counter, OrderedDict
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

from cw1.checking import feedback

from .results import STATUSES, CheckerResult, StudentRecord
from .rubric import Rubric

__all__ = ["Summary", "summarise", "normalise_cause", "main_cause"]

_FAILED = ("fail", "error")
_LOCATION = re.compile(r"\s*\((?:[^()]*\bline \d+|[^()\s]+:\d+)\)\s*$")


def normalise_cause(text: str) -> str:
    """A cause without its trailing location: 'NameError: x (node.py line 42)' -> 'NameError: x'."""
    return _LOCATION.sub("", " ".join(str(text).split()))


def main_cause(record: StudentRecord, result: Optional[CheckerResult], part: str) -> str:
    """The main cause of one part of one student, "" when nothing of it failed (advice is no
    failure): for a checked part its first cause (:func:`cw1.checking.feedback.main_cause`: the
    cause explaining the most failed checks, else a failed check's name and detail); for a part
    that was not checked, its state and why (``not built: …``)."""
    state = record.part_states.get(part, "not checked")
    entry = result.parts.get(part) if result is not None else None
    if state != "checked" or not entry:
        why = record.why_parts.get(part, "")
        return " ".join(("%s: %s" % (state, why) if why else state).split())
    return " ".join(feedback.main_cause(entry).split())


@dataclass
class Summary:
    """The figures of a cohort (see the module).

    check_rates: (part, check, students whose check passed, students whose result has it);
    check_advice: {(part, check): students whose check was advice}; causes: (cause of failures,
    students), most common first; advice: (cause of advice, students), most common first.
    """

    students: int
    by_status: Dict[str, int]
    totals: List[float]
    max_total: float
    histogram: List[Tuple[float, float, int]]
    check_rates: List[Tuple[str, str, int, int]]
    causes: List[Tuple[str, int]]
    part_means: Dict[str, float] = field(default_factory=dict)
    check_advice: Dict[Tuple[str, str], int] = field(default_factory=dict)
    advice: List[Tuple[str, int]] = field(default_factory=list)

    @property
    def mean(self) -> float:
        return statistics.mean(self.totals) if self.totals else float("nan")

    @property
    def median(self) -> float:
        return statistics.median(self.totals) if self.totals else float("nan")


def _histogram(totals: List[float], top: float, bins: int = 10) -> List[Tuple[float, float, int]]:
    top = top if top > 0 else max(totals + [1.0])
    width = top / bins
    counts = [0] * bins
    for t in totals:
        i = min(int(t / width), bins - 1) if width > 0 else 0
        counts[max(i, 0)] += 1
    return [(round(i * width, 6), round((i + 1) * width, 6), c) for i, c in enumerate(counts)]


def summarise(records: List[StudentRecord], results: Dict[str, Optional[CheckerResult]],
              marks: Dict[str, Dict[str, float]], rubric: Rubric, top_causes: int = 10) -> Summary:
    """The :class:`Summary` of records, their checker results and their marks ({student: {part: marks}})."""
    by_status = OrderedDict((s, 0) for s in STATUSES)
    for r in records:
        by_status[r.status] = by_status.get(r.status, 0) + 1
    totals = [sum(marks.get(r.student, {}).values()) for r in records]
    seen: "OrderedDict[Tuple[str, str], List[int]]" = OrderedDict()
    for part in rubric.part_keys:
        for name in rubric.parts.get(part, {}):
            seen[(part, name)] = [0, 0]
    causes, advice_causes, advice_counts = Counter(), Counter(), Counter()
    for r in records:
        mine, mine_advice = set(), set()
        result = results.get(r.student)
        if result is not None:
            for part in rubric.part_keys:
                entry = result.parts.get(part)
                if not entry or r.part_states.get(part) != "checked":
                    continue
                names = set()
                for c in entry.get("checks") or ():
                    name = c.get("name")
                    if name in names:
                        continue
                    names.add(name)
                    row = seen.setdefault((part, name), [0, 0])
                    row[1] += 1
                    status = str(c.get("status", "")).lower()
                    if status == "pass":
                        row[0] += 1
                    elif status == "advice":
                        advice_counts[(part, name)] += 1
                        if c.get("cause"):
                            mine_advice.add(normalise_cause(c["cause"]))
                    elif status in _FAILED and c.get("cause"):
                        mine.add(normalise_cause(c["cause"]))
        for item in [r.build.get("stack") or {}] + list((r.build.get("alone") or {}).values()):
            if item and not item.get("ok") and item.get("first_error"):
                mine.add("build: " + normalise_cause(item["first_error"]))
        causes.update(mine)
        advice_causes.update(mine_advice)
    order = {k: i for i, k in enumerate(seen)}      # rubric checks first, then as they came
    parts = list(rubric.part_keys)
    rates = sorted(((p, n, v[0], v[1]) for (p, n), v in seen.items() if v[1]),
                   key=lambda r: (parts.index(r[0]) if r[0] in parts else len(parts), order[(r[0], r[1])]))
    part_means = {}
    for part in rubric.part_keys:
        values = [marks.get(r.student, {}).get(part, 0.0) for r in records]
        part_means[part] = statistics.mean(values) if values else float("nan")
    ordered = sorted(causes.items(), key=lambda kv: (-kv[1], kv[0]))[:top_causes]
    ordered_advice = sorted(advice_causes.items(), key=lambda kv: (-kv[1], kv[0]))[:top_causes]
    return Summary(len(records), dict(by_status), totals, rubric.total, _histogram(totals, rubric.total),
                   rates, ordered, part_means, dict(advice_counts), ordered_advice)

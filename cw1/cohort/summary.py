"""The statistics of a graded cohort (no ROS): marks, statuses, pass rates, the common mistakes.

:func:`summarise` gives a :class:`Summary`: how many students of each status, the totals and
their histogram (ten bins over the rubric's total), the pass rate of every check (students whose
check passed / students whose result has it; advice, which is no failure, counted apart), the
most common mistakes, each named mistake counted on its own, once per student
(:func:`student_mistakes`: every difference of a Q5 part's DH table by part, row and parameter,
"Q5b: d1 wrong", "Q5d: joint 5 turned the other way", a kind every row of the table shares once,
"Q5b: lengths in millimetres"; every other cause of a failed check, or of advice that costs marks,
by part, with a trailing ``(file line N)`` dropped so that one mistake on different lines is one;
the builds' first errors) and, apart from them, the most common causes of advice.

:func:`main_cause` is the one cause a gradebook row shows for a part first, :func:`lost_causes`
every cause of its lost marks; :func:`why_not_checked` the reason of a part that was not
checked, as every page gives it.
"""
from __future__ import annotations

import re
import statistics
from collections import Counter, OrderedDict
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

from cw1.checking import feedback
from cw1.checking.results import PART_LABELS
from cw1.checking.source_lines import strip_pointer

from .results import STATUSES, CheckerResult, StudentRecord
from .rubric import Rubric

__all__ = ["Summary", "summarise", "normalise_cause", "main_cause", "lost_causes", "cause_list", "why_not_checked",
           "named_cause", "NOT_FOUND", "student_mistakes", "difference_labels"]

_FAILED = ("fail", "error")
_LOCATION = re.compile(r"\s*\((?:[^()]*\bline \d+|[^()\s]+:\d+)\)\s*$")


def normalise_cause(text: str) -> str:
    """A cause without its trailing location: 'NameError: x (node.py line 42)' -> 'NameError: x',
    'd1 = 0.075 m; the figure's is 0.147 m — node.py line 37: `d = [...]`' -> the first sentence."""
    return _LOCATION.sub("", strip_pointer(" ".join(str(text).split())))


#: The short name of each kind of table difference: (param, the student's value for a form) ->
#: (the words for one row (its number in them), the words when every row of the table has it),
#: in the order the diagnosis names them (cw1.checking.diagnose).
_KINDS = OrderedDict([
    (("form", "no rotation"), ("frame %d without rotation", "frames without rotation")),
    (("form", "not rigid"), ("frame %d's rotation not orthonormal", "rotations not orthonormal")),
    (("form", "millimetres"), ("frame %d's lengths in millimetres", "lengths in millimetres")),
    (("scale", None), ("joint %d read as degrees", "joint readings as degrees")),
    (("form", "modified"), ("row %d a modified DH link", "modified (Craig) DH")),
    (("joint", None), ("frame %d driven by another reading", "every frame driven by another reading")),
    (("sign", None), ("joint %d turned the other way", "every joint turned the other way")),
    (("form", "not DH"), ("frame %d not a DH link", "no frame a DH link")),
])
_SYMBOLS = {"a": "a", "alpha": "α", "d": "d", "theta": "θ"}
_NAMED = re.compile(r"^(a|α|d|θ)(\d)\b")


def difference_labels(table: Optional[feedback.DHTable]) -> List[str]:
    """The mistakes of a DH table, each once, short and whole: one per difference by row and
    parameter ("d1 wrong", "α4 wrong", "θ2 offset wrong", "joint 5 turned the other way"), a
    kind that every row with frames has once ("every joint turned the other way", "lengths in
    millimetres").  A parameter is named as its difference names it (a modified table's row 3
    holds a2)."""
    if table is None:
        return []
    framed = {r.row for r in table.student if r.form != "no frames"}
    out: List[str] = []
    kinds: Dict[Tuple[str, Optional[str]], List[int]] = {}
    for d in table.differences:
        if d.param in _SYMBOLS:
            m = _NAMED.match(d.words)
            name = m.group(0) if m else "%s%s" % (_SYMBOLS[d.param], d.row or "")
            label = "%s offset wrong" % name if d.param == "theta" else "%s wrong" % name
        else:
            key = (d.param, str(d.student) if d.param == "form" else None)
            if key in _KINDS and d.row is not None:
                kinds.setdefault(key, []).append(d.row)
                continue
            label = d.words if d.param == "form" or key not in _KINDS else _KINDS[key][1]
        if label and label not in out:
            out.append(label)
    first: List[str] = []
    for key, (one, every) in _KINDS.items():
        rows = kinds.get(key)
        if not rows:
            continue
        if len(framed) > 1 and set(rows) >= framed:
            first.append(every)
        else:
            first += [one % r for r in sorted(set(rows))]
    return first + out


def student_mistakes(record: StudentRecord, result: Optional[CheckerResult], rubric: Rubric) -> List[str]:
    """The named mistakes of one student, each once (see the module): "Q5b: d1 wrong",
    "Q4 quat2rodrigues: the classical Rodrigues parameters …", "build: …"."""
    out: List[str] = []

    def add(text):
        if text and text not in out:
            out.append(text)

    for part in rubric.part_keys:
        entry = result.parts.get(part) if result is not None else None
        if not entry or record.part_states.get(part) not in ("checked", "missing"):
            continue
        label = PART_LABELS.get(part, part)
        table = feedback.part_table(entry)
        said = set(table.causes) | {d.words for d in table.differences} if table is not None else set()
        for m in difference_labels(table):
            add("%s: %s" % (label, m))
        for cause in feedback.part_causes(entry, rubric.counted_advice(part, entry)):
            if not cause.text or cause.advice or cause.text in said:
                continue
            if table is not None and table.differences and all(n.endswith("(a)") for n, _ in cause.checks):
                continue              # the level (a) check's sentences: its table's differences say them
            add("%s: %s" % (label, normalise_cause(cause.text)))
    for item in [record.build.get("stack") or {}] + list((record.build.get("alone") or {}).values()):
        if item and not item.get("ok") and item.get("first_error"):
            add("build: " + normalise_cause(item["first_error"]))
    return out


#: What a part that was not checked says when nothing more is known of it.
NOT_FOUND = "not found by the checker"


def named_cause(entry: Optional[dict]) -> str:
    """The first cause in words of a part of the checker's result (failing checks only), "" when
    no failing check of it has one: why the checker did not find a part, as it says it (the
    callback's exception and line, the process's first error)."""
    named = [c.text for c in feedback.part_causes(entry) if c.text and not c.advice] if entry else []
    return named[0] if named else ""


def why_not_checked(record: StudentRecord, result: Optional[CheckerResult], part: str) -> str:
    """Why a part was not checked ("" for a checked one): for a part the checker did not find
    (``missing``), the reason that decided it, as the checker gives it (the cause of its failing
    check, or its process's first error: :func:`cw1.checking.feedback.main_cause` of the part in
    the result); else the grader's reason (``no node``, ``not built``, …: ``why_parts``).  The
    generic "not found by the checker" only where no more is known."""
    state = record.part_states.get(part, "not checked")
    if state == "checked":
        return ""
    entry = result.parts.get(part) if result is not None else None
    why = record.why_parts.get(part, "")
    if state == "missing" and entry:
        # the checker's named cause; else the grader's reason; else what the checker saw
        why = named_cause(entry) or (why if why and why != NOT_FOUND else feedback.main_cause(entry) or why)
    return " ".join((why or (NOT_FOUND if state == "missing" else "")).split())


def main_cause(record: StudentRecord, result: Optional[CheckerResult], part: str,
               rubric: Optional[Rubric] = None) -> str:
    """The main cause of one part of one student, "" when it lost nothing: for a checked part its
    first cause (:func:`cw1.checking.feedback.main_cause`: the cause explaining the most failed
    checks, else a failed check's name and detail), advice that costs marks by the rubric counted
    as a failure, so a part that passes but lost marks names why; for a part that was not
    checked, its state and :func:`why_not_checked` (``missing: AssertionError …``)."""
    state = record.part_states.get(part, "not checked")
    entry = result.parts.get(part) if result is not None else None
    if state != "checked" or not entry:
        why = why_not_checked(record, result, part)
        return " ".join(("%s: %s" % (state, why) if why else state).split())
    counted = rubric.counted_advice(part, entry) if rubric is not None else ()
    return " ".join(feedback.main_cause(entry, counted).split())


def lost_causes(record: StudentRecord, result: Optional[CheckerResult], part: str,
                rubric: Optional[Rubric] = None) -> List[str]:
    """Every cause of one part of one student that took marks, most important first ([] when it
    lost nothing): :func:`main_cause`, then the part's other causes of failed checks (and of
    advice that costs marks by the rubric), each once, in the order of
    :func:`cw1.checking.feedback.part_causes`; a failed check no cause explains gives its name and
    detail.  A part that was not checked has one: its state and why."""
    entry = result.parts.get(part) if result is not None else None
    if record.part_states.get(part, "not checked") != "checked" or not entry:
        return cause_list(main_cause(record, result, part, rubric))
    counted = rubric.counted_advice(part, entry) if rubric is not None else ()
    out: List[str] = []
    for c in feedback.part_causes(entry, counted):
        text = " ".join((c.text or c.line()).split())
        if not c.advice and text not in out:
            out.append(text)
    return out


def cause_list(causes) -> List[str]:
    """A part's causes as :func:`lost_causes` gives them, from such a list or one cause ("" or
    None: none)."""
    return [c for c in ([causes] if isinstance(causes, str) else causes or ()) if c]


@dataclass
class Summary:
    """The figures of a cohort (see the module).

    check_rates: (part, check, students whose check passed, students whose result has it);
    check_advice: {(part, check): students whose check was advice}; causes: (mistake, students)
    of :func:`student_mistakes`, most common first; advice: (cause of advice that costs nothing,
    students), most common first.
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
              marks: Dict[str, Dict[str, float]], rubric: Rubric, top_causes: int = 15) -> Summary:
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
                        if c.get("cause") and name not in rubric.counted_advice(part, entry):
                            mine_advice.add(normalise_cause(c["cause"]))
        mine.update(student_mistakes(r, result, rubric))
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

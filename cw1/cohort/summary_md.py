"""``OUT/summary.md``: the cohort's summary for the marker (Markdown, no ROS)."""
from __future__ import annotations

import math

from cw1.checking.results import PART_LABELS

from .limits import no_cgroup_note
from .rubric import format_marks
from .summary import Summary

__all__ = ["summary_markdown"]


def _n(value) -> str:
    return "-" if isinstance(value, float) and math.isnan(value) else format_marks(value)


def _cell(text) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def summary_markdown(summary: Summary, run: dict, picture: str = "summary.png") -> str:
    """The summary page.  run: the run's facts (``OUT/run.json``: sandbox, shard, interrupted,
    not_graded, skipped_entries, checker_version, rubric_name, merged_from, no_sandbox_runs,
    capacity)."""
    out = ["# Cohort summary", ""]
    if not run.get("sandbox", True):
        where = ", ".join(run.get("no_sandbox_runs") or []) or "this run"
        out += ["**--no-sandbox: student code ran with the marker's own privileges, network and files (%s).**"
                % where, ""]
    if no_cgroup_note(run):
        out += ["**%s**" % no_cgroup_note(run), ""]
    facts = ["%d students" % summary.students]
    if run.get("shard"):
        facts.append("shard %s" % run["shard"])
    if run.get("merged_from"):
        facts.append("merged from %d outputs" % len(run["merged_from"]))
    if run.get("checker_version"):
        facts.append("checker %s" % run["checker_version"])
    if run.get("rubric_name"):
        facts.append("rubric: %s" % run["rubric_name"])
    out += ["; ".join(facts) + ".", ""]
    if run.get("interrupted"):
        out += ["**Interrupted**: %d selected students were not graded: %s." % (
            len(run.get("not_graded") or []), ", ".join(run.get("not_graded") or []) or "-"), ""]
    if run.get("skipped_entries"):
        out += ["Entries of the cohort folder that are no submission (skipped): %s." % ", ".join(
            run["skipped_entries"]), ""]
    out += ["![marks, pass rates and common causes](%s)" % picture, "",
            "## Status", "", "| status | students |", "|---|---|"]
    for status, count in summary.by_status.items():
        out.append("| %s | %d |" % (status, count))
    out += ["", "## Marks", "",
            "Total out of %s: mean %s, median %s, lowest %s, highest %s." % (
                format_marks(summary.max_total), _n(summary.mean), _n(summary.median),
                _n(min(summary.totals)) if summary.totals else "-",
                _n(max(summary.totals)) if summary.totals else "-"), "",
            "| marks | students |", "|---|---|"]
    for lo, hi, count in summary.histogram:
        out.append("| %s to %s | %d |" % (format_marks(lo), format_marks(hi), count))
    out += ["", "| part | mean marks |", "|---|---|"]
    for part, mean in summary.part_means.items():
        out.append("| %s | %s |" % (PART_LABELS.get(part, part), _n(mean)))
    out += ["", "## Pass rate of each check", "",
            "Advice is no failure: it is counted apart (what the rubric gives it is in the rubric).", "",
            "| part | check | passed | advice | failed | of | rate |", "|---|---|---|---|---|---|---|"]
    for part, name, passed, seen in summary.check_rates:
        advice = summary.check_advice.get((part, name), 0)
        out.append("| %s | %s | %d | %d | %d | %d | %s %% |" % (
            PART_LABELS.get(part, part), _cell(name), passed, advice, seen - passed - advice, seen,
            format_marks(100.0 * passed / seen)))
    out += ["", "## The most common mistakes", "",
            "Each named mistake on its own, once per student: a DH table's differences by part, row and parameter "
            "(a kind every row shares, once), the other causes of failed checks (and of advice that costs marks) "
            "by part, failed builds (advice below).", ""]
    if summary.causes:
        out += ["| mistake | students |", "|---|---|"]
        out += ["| %s | %d |" % (_cell(c), n) for c, n in summary.causes]
    else:
        out.append("None named.")
    if summary.advice:
        out += ["", "## The most common advice", "", "| advice | students |", "|---|---|"]
        out += ["| %s | %d |" % (_cell(c), n) for c, n in summary.advice]
    return "\n".join(out) + "\n"

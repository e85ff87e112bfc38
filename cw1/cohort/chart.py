"""``OUT/summary.png``: the marks' histogram, the pass rate of each check and the most common
mistakes, each counted on its own (:func:`cw1.cohort.summary.student_mistakes`), in one picture
(matplotlib with its Agg backend: no display needed; no ROS).

Each check's bar is split into passed (green), advice (blue: no failure, never painted as one)
and failed or errored (red), in per cent of the students whose result has the check.  The
mistakes are those of failed checks (and of advice that costs marks) and failed builds only.  Labels are whole: long ones are wrapped onto
more lines, never cut off, and each row is as tall as its label needs.
"""
from __future__ import annotations

import textwrap
from typing import List, Tuple

from .rubric import format_marks
from .summary import Summary

__all__ = ["write_chart", "wrap_label", "PASSED_COLOUR", "ADVICE_COLOUR", "FAILED_COLOUR"]

PASSED_COLOUR, ADVICE_COLOUR, FAILED_COLOUR = "#55a868", "#4c72b0", "#c44e52"
_LINE_INCH = 0.13          # the height of one label line of 6.5 points, with its spacing


def wrap_label(text: str, width: int) -> List[str]:
    """The lines of a label: whitespace runs made one space, wrapped at width characters (a word
    longer than width is broken, never dropped); [''] for an empty label."""
    return textwrap.wrap(" ".join(str(text).split()), width, break_long_words=True,
                         break_on_hyphens=False) or [""]


def _rows_height(labels: List[List[str]]) -> float:
    return sum(max(0.26, _LINE_INCH * len(lines) + 0.08) for lines in labels)


def _positions(labels: List[List[str]]) -> Tuple[List[float], float]:
    """(the y of each row, top first; the height of all): a row is as tall as its label's lines."""
    ys, y = [], 0.0
    for lines in reversed(labels):
        step = max(1.0, 0.55 * len(lines))
        ys.append(y + step / 2)
        y += step
    return ys[::-1], y


def write_chart(summary: Summary, path: str, title: str = "Cohort"):
    """Write the summary picture to path (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rates = summary.check_rates
    causes = summary.causes
    rate_labels = [wrap_label("%s: %s" % (p, n), 45) for p, n, _, _ in rates]
    cause_labels = [wrap_label(c, 70) for c, _ in causes]
    heights = [3.0, max(1.5, _rows_height(rate_labels) + 1.0), max(1.2, _rows_height(cause_labels) + 0.9)]
    fig, axes = plt.subplots(3, 1, figsize=(11, sum(heights) + 1.0),
                             gridspec_kw={"height_ratios": heights})
    ax = axes[0]
    lefts = [lo for lo, _, _ in summary.histogram]
    widths = [hi - lo for lo, hi, _ in summary.histogram]
    counts = [c for _, _, c in summary.histogram]
    ax.bar(lefts, counts, width=widths, align="edge", color="#7f8c99", edgecolor="white")
    ax.set_xlim(0, summary.max_total or 1)
    ax.set_xlabel("total marks (of %s)" % format_marks(summary.max_total))
    ax.set_ylabel("students")
    ax.set_title("%s: %d students, mean %s" % (title, summary.students,
                                               format_marks(summary.mean) if summary.totals else "-"))
    ax.yaxis.get_major_locator().set_params(integer=True)

    ax = axes[1]
    if rates:
        ys, y = _positions(rate_labels)
        passed = [100.0 * a / b for _, _, a, b in rates]
        advice = [100.0 * summary.check_advice.get((p, n), 0) / b for p, n, _, b in rates]
        failed = [max(0.0, 100.0 - a - v) for a, v in zip(passed, advice)]
        ax.barh(ys, passed, color=PASSED_COLOUR, label="passed")
        ax.barh(ys, advice, left=passed, color=ADVICE_COLOUR, label="advice (no failure)")
        ax.barh(ys, failed, left=[a + v for a, v in zip(passed, advice)], color=FAILED_COLOUR,
                label="failed (or errored)")
        ax.set_yticks(ys)
        ax.set_yticklabels(["\n".join(lines) for lines in rate_labels], fontsize=6.5)
        ax.set_ylim(0, y)
        for yy, (_, _, a, b) in zip(ys, rates):
            ax.text(101, yy, "%d/%d" % (a, b), va="center", fontsize=6)
        ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, fontsize=7, frameon=False)
    ax.set_xlim(0, 112)
    ax.set_xlabel("students whose check passed, was advice, failed (%)")

    ax = axes[2]
    if causes:
        ys, y = _positions(cause_labels)
        ax.barh(ys, [n for _, n in causes], color=FAILED_COLOUR)
        ax.set_yticks(ys)
        ax.set_yticklabels(["\n".join(lines) for lines in cause_labels], fontsize=6.5)
        ax.set_ylim(0, y)
        ax.xaxis.get_major_locator().set_params(integer=True)
    else:
        ax.text(0.5, 0.5, "no named mistakes", ha="center", va="center", transform=ax.transAxes)
        ax.set_yticks([])
    ax.set_xlabel("students who made this mistake (the most common, each counted on its own)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

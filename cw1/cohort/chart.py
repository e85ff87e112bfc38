"""``OUT/summary.png``: the marks' histogram, the pass rate of each check and the most common
causes, in one picture (matplotlib with its Agg backend: no display needed; no ROS)."""
from __future__ import annotations

import textwrap

from .rubric import format_marks
from .summary import Summary

__all__ = ["write_chart"]


def _short(text: str, width: int = 60) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= width else text[:width - 3] + "..."


def write_chart(summary: Summary, path: str, title: str = "Cohort"):
    """Write the summary picture to path (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rates = summary.check_rates
    causes = summary.causes
    heights = [3.0, max(1.5, 0.26 * len(rates) + 0.8), max(1.2, 0.34 * len(causes) + 0.8)]
    fig, axes = plt.subplots(3, 1, figsize=(10, sum(heights) + 1.0),
                             gridspec_kw={"height_ratios": heights})
    ax = axes[0]
    lefts = [lo for lo, _, _ in summary.histogram]
    widths = [hi - lo for lo, hi, _ in summary.histogram]
    counts = [c for _, _, c in summary.histogram]
    ax.bar(lefts, counts, width=widths, align="edge", color="#4c72b0", edgecolor="white")
    ax.set_xlim(0, summary.max_total or 1)
    ax.set_xlabel("total marks (of %s)" % format_marks(summary.max_total))
    ax.set_ylabel("students")
    ax.set_title("%s: %d students, mean %s" % (title, summary.students,
                                               format_marks(summary.mean) if summary.totals else "-"))
    ax.yaxis.get_major_locator().set_params(integer=True)

    ax = axes[1]
    if rates:
        labels = ["%s: %s" % (p, _short(n, 40)) for p, n, _, _ in rates]
        values = [100.0 * a / b for _, _, a, b in rates]
        ys = list(range(len(rates)))[::-1]
        ax.barh(ys, values, color=["#55a868" if v >= 50 else "#c44e52" for v in values])
        ax.set_yticks(ys)
        ax.set_yticklabels(labels, fontsize=7)
        for y, (_, _, a, b) in zip(ys, rates):
            ax.text(101, y, "%d/%d" % (a, b), va="center", fontsize=6)
    ax.set_xlim(0, 112)
    ax.set_xlabel("pass rate of each check (%)")

    ax = axes[2]
    if causes:
        ys = list(range(len(causes)))[::-1]
        ax.barh(ys, [n for _, n in causes], color="#dd8452")
        ax.set_yticks(ys)
        ax.set_yticklabels(["\n".join(textwrap.wrap(_short(c, 110), 60)) for c, _ in causes], fontsize=6)
        ax.xaxis.get_major_locator().set_params(integer=True)
    else:
        ax.text(0.5, 0.5, "no named causes", ha="center", va="center", transform=ax.transAxes)
        ax.set_yticks([])
    ax.set_xlabel("students with this cause (the most common)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

"""The pages of the similarity report: ``OUT/similarity.html`` and ``OUT/similarity/<a>__<b>.html``.

Self-contained HTML (inline CSS, no script, nothing fetched: they work offline and from a
copied folder).  Every piece of student text (code, file names, the checker's words) is
escaped.  The ranking page lists the pairs by score (highest first), each row linking to the
side-by-side page of the pair; then the groups of submissions with the same DH table and the
same mistakes.  Both say that similarity is something to look at, not proof.
"""
from __future__ import annotations

import html
from typing import Dict, List, Sequence, Tuple

__all__ = ["NOT_PROOF", "pair_file", "ranking_page", "pair_page", "percent"]

NOT_PROOF = ("Similarity is something to look at, not proof. Every student starts from the same template and "
             "solves the same small problems, so honest submissions can be alike (a standard formula is written "
             "the same way by everyone). Read the code side by side, and talk to the students, before "
             "concluding anything.")

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;margin:1.5em;color:#1b1b1b;
background:#fff;line-height:1.4}
h1{font-size:1.5em;margin:0 0 .4em}h2{font-size:1.2em;margin:1.4em 0 .4em}h3{font-size:1em;margin:1em 0 .2em}
.notproof{border-left:6px solid #c77d00;background:#fff6e0;padding:.6em .9em;max-width:62em}
.facts{color:#444;max-width:62em}
table{border-collapse:collapse;margin:.4em 0}th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left;
vertical-align:top}th{background:#f0f0f0}td.num{text-align:right;font-variant-numeric:tabular-nums}
tr.flagged td{background:#fde8e8}tr.flagged td.rank{font-weight:bold}
.badge{display:inline-block;background:#b3261e;color:#fff;border-radius:3px;padding:0 .35em;font-size:.85em}
ul.mistakes{margin:0;padding-left:1.2em}
.cols{display:grid;grid-template-columns:minmax(0,1fr) minmax(0,1fr);gap:1em}
.code{display:flex;border:1px solid #ccc;overflow-x:auto;background:#fafafa}
.code pre{margin:0;padding:.3em .5em;font:12px/1.35 "DejaVu Sans Mono",monospace;white-space:pre}
.code pre.ln{color:#888;text-align:right;border-right:1px solid #ddd;background:#f0f0f0;user-select:none}
mark.match{background:#ffb3b3;color:inherit}span.template{color:#8a8a8a;background:#ececec}
.legend mark,.legend span{padding:0 .3em}
"""


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def percent(share: float) -> str:
    """A share (0..1) as a whole percentage: '97 %'."""
    return "%d %%" % int(round(100.0 * share))


def pair_file(a: str, b: str) -> str:
    """The side-by-side page of a pair, relative to OUT: ``similarity/<a>__<b>.html``."""
    return "similarity/%s__%s.html" % (a, b)


def _page(title: str, body: List[str]) -> str:
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            "<title>%s</title>\n<style>%s</style>\n</head>\n<body>\n%s\n</body>\n</html>\n"
            % (_e(title), _CSS, "\n".join(body)))


def _who(key: str, names: Dict[str, str], prefix: str = "") -> str:
    name = names.get(key, "")
    label = _e(key) + (" (%s)" % _e(name) if name else "")
    return "<a href=\"%s%s/report.html\">%s</a>" % (prefix, _e(key), label)


def _mistake_list(mistakes: Sequence) -> str:
    items = "".join("<li>%s: %s</li>" % (_e(m.part), _e(m.words or "row %s, %s is %s" % (m.row, m.param, m.value)))
                    for m in mistakes)
    return "<ul class=\"mistakes\">%s</ul>" % items if items else ""


def ranking_page(facts: Dict[str, str], pairs: Sequence, shared: Dict[Tuple[str, str], Sequence],
                 groups: Sequence, group_counts: Dict[str, int], names: Dict[str, str],
                 not_compared: Dict[str, str], with_page: Sequence[Tuple[str, str]]) -> str:
    """OUT/similarity.html.  facts: [label: text] lines of how it was made; pairs: the listed
    :class:`~cw1.cohort.similarity.Pair` s, highest first; shared: {(a, b): mistakes the pair's
    tables share}; groups: :class:`~cw1.cohort.table_mistakes.Group` s; group_counts: {part:
    submissions whose table of that part was read}; names: {key: full name}; not_compared:
    {key: why}; with_page: the pairs that have a side-by-side page."""
    pages = set(with_page)
    body = ["<h1>Similar submissions</h1>", "<p class=\"notproof\"><strong>%s</strong></p>" % _e(NOT_PROOF),
            "<p class=\"facts\">%s</p>" % "<br>\n".join("%s: %s" % (_e(k), _e(v)) for k, v in facts.items()),
            "<h2>Pairs, most similar first</h2>"]
    if pairs:
        body.append("<table id=\"pairs\">\n<thead><tr><th>#</th><th>student A</th><th>student B</th>"
                    "<th>A's code also in B</th><th>B's code also in A</th><th>shared fingerprints</th>"
                    "<th>same table mistakes</th><th>code</th></tr></thead>\n<tbody>")
        for i, p in enumerate(pairs, 1):
            mistakes = shared.get((p.a, p.b), ())
            link = ("<a class=\"side\" href=\"%s\">side by side</a>" % _e(pair_file(p.a, p.b))
                    if (p.a, p.b) in pages else "")
            body.append(
                "<tr class=\"pair%s\" data-a=\"%s\" data-b=\"%s\" data-score=\"%.4f\"><td class=\"rank num\">%d%s</td>"
                "<td>%s</td><td>%s</td><td class=\"num\">%s</td><td class=\"num\">%s</td><td class=\"num\">%d</td>"
                "<td>%s</td><td>%s</td></tr>"
                % (" flagged" if p.flagged else "", _e(p.a), _e(p.b), p.score, i,
                   " <span class=\"badge\">look</span>" if p.flagged else "", _who(p.a, names), _who(p.b, names),
                   percent(p.share_a), percent(p.share_b), p.shared,
                   "%d: %s" % (len(mistakes), _mistake_list(mistakes)) if mistakes else "", link))
        body.append("</tbody></table>")
    else:
        body.append("<p>No pair of submissions shares any code beyond the boilerplate.</p>")
    body.append("<h2>Same DH table, same mistakes</h2>")
    body.append("<p class=\"facts\">Submissions whose node implements the same table with the same mistakes "
                "(the table the checker read off their frames; a mistake is compared by part, row, parameter and "
                "the student's value to 3 decimals). A right table is not a shared mistake; a mistake many "
                "students make says less than a rare one.</p>")
    if groups:
        body.append("<table id=\"tables\">\n<thead><tr><th>part</th><th>submissions</th><th>of those read</th>"
                    "<th>the mistakes they share</th><th>code</th></tr></thead>\n<tbody>")
        for g in groups:
            links = []
            for i, a in enumerate(g.keys):
                for b in g.keys[i + 1:]:
                    if (a, b) in pages:
                        links.append("<a href=\"%s\">%s and %s</a>" % (_e(pair_file(a, b)), _e(a), _e(b)))
            body.append("<tr class=\"group\" data-part=\"%s\" data-keys=\"%s\"><td>%s</td><td>%s</td>"
                        "<td class=\"num\">%d of %d</td><td>%s</td><td>%s</td></tr>"
                        % (_e(g.part), _e(" ".join(g.keys)), _e(g.part), ", ".join(_who(k, names) for k in g.keys),
                           len(g.keys), group_counts.get(g.part, 0), _mistake_list(g.mistakes),
                           "<br>".join(links)))
        body.append("</tbody></table>")
    else:
        body.append("<p>No two submissions have the same mistakes in their tables.</p>")
    if not_compared:
        body.append("<h2>Not compared</h2><ul id=\"not-compared\">%s</ul>" % "".join(
            "<li>%s: %s</li>" % (_e(k), _e(v)) for k, v in sorted(not_compared.items())))
    return _page("Similar submissions", body)


def _code(view: dict) -> str:
    text = view["text"]
    parts = []
    for start, end, kind in view["spans"]:
        chunk = _e(text[start:end])
        if kind == "match":
            parts.append("<mark class=\"match\">%s</mark>" % chunk)
        elif kind == "template":
            parts.append("<span class=\"template\">%s</span>" % chunk)
        else:
            parts.append(chunk)
    lines = text.count("\n") + (0 if text.endswith("\n") else 1)
    numbers = "\n".join(str(i) for i in range(1, max(1, lines) + 1))
    return "<div class=\"code\"><pre class=\"ln\">%s</pre><pre class=\"src\">%s</pre></div>" % (numbers, "".join(parts))


def _side(key: str, names: Dict[str, str], files: Dict[str, dict], other: str) -> str:
    out = ["<div class=\"col\" data-student=\"%s\"><h2>%s</h2>" % (_e(key), _who(key, names, "../"))]
    if not files:
        out.append("<p>No code files beyond the boilerplate.</p>")
    for name in sorted(files):
        view = files[name]
        matched = sum(e - s for s, e, kind in view["spans"] if kind == "match")
        out.append("<h3>%s</h3><p class=\"facts\">%s</p>%s" % (
            _e(name), _e("%d characters found in %s: %s" % (matched, other, ", ".join(view["matches"])))
            if view["matches"] else "nothing of it found in %s" % _e(other), _code(view)))
    out.append("</div>")
    return "".join(out)


def pair_page(pair, views: Dict[str, Dict[str, dict]], names: Dict[str, str], mistakes: Sequence,
              boilerplate: str) -> str:
    """OUT/similarity/<a>__<b>.html: the pair's figures, the table mistakes its submissions share,
    and both submissions' files side by side, the regions found in the other marked."""
    body = ["<p><a href=\"../similarity.html\">all pairs</a></p>",
            "<h1>%s and %s</h1>" % (_e(pair.a), _e(pair.b)),
            "<p class=\"notproof\"><strong>%s</strong></p>" % _e(NOT_PROOF),
            "<p class=\"facts\">%s of %s's code (%s left out) is also in %s's; %s of %s's is also in %s's; "
            "%d fingerprints shared.%s</p>" % (
                percent(pair.share_a), _e(pair.a), _e(boilerplate), _e(pair.b), percent(pair.share_b), _e(pair.b),
                _e(pair.a), pair.shared, " <span class=\"badge\">look</span>" if pair.flagged else ""),
            "<p class=\"legend\"><mark class=\"match\">found in the other submission</mark> "
            "<span class=\"template\">boilerplate (left out)</span> unmarked: its own</p>"]
    if mistakes:
        body.append("<h2>Table mistakes both make</h2>%s" % _mistake_list(mistakes))
    body.append("<div class=\"cols\">%s%s</div>" % (_side(pair.a, names, views["a"], pair.b),
                                                    _side(pair.b, names, views["b"], pair.a)))
    return _page("%s and %s: similar code" % (pair.a, pair.b), body)

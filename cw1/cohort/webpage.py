"""Self-contained HTML pages of the cohort's outputs, made from their Markdown (no ROS).

:func:`render_markdown` turns Markdown into HTML with the ``markdown`` library (Debian's
``python3-markdown``) and its ``tables`` extension, with nothing raw getting through: raw HTML in
the text (a ``<script>`` in a student's log line, an ``<img onerror=…>``) is text, shown as typed;
links keep only http, https, mailto and relative targets (a ``javascript:`` link loses its
target); an image shows only when it is a relative path or a ``data:image/…`` URL, else its alt
text (nothing is fetched).  :func:`html_page` wraps a body in one page with the package's inline
CSS and a Content-Security-Policy that allows nothing but that CSS (and, for the marker's index,
its own inline script and the images beside it); the page reads the same with scripts off.
:func:`report_page` is a student's feedback page (``OUT/<student>/report.html``, the file in the
feedback zip): their ``report.md``, rendered, its pictures embedded as data: URLs.
"""
from __future__ import annotations

import functools
import html
import re
from typing import Dict, Optional

__all__ = ["CSS", "REPORT_POLICY", "render_markdown", "html_page", "report_page", "escape"]

#: The policy of a student's page: no script, nothing fetched, only the inline style.
REPORT_POLICY = "default-src 'none'; style-src 'unsafe-inline'; img-src data:"
_SAFE_SCHEMES = ("http", "https", "mailto")
_SCHEME = re.compile(r"^\s*([A-Za-z][A-Za-z0-9+.-]*):")

CSS = """
:root { color-scheme: light; }
body { font: 15px/1.45 "DejaVu Sans", "Helvetica Neue", Arial, sans-serif; color: #1d2329; background: #fff;
       margin: 0; padding: 1.2em 1.6em 3em; }
main { max-width: 75em; }
h1 { font-size: 1.5em; margin: 0.2em 0 0.6em; } h2 { font-size: 1.25em; margin-top: 1.6em; }
h3 { font-size: 1.08em; margin-top: 1.3em; } h4, h5, h6 { font-size: 1em; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.92em; }
th, td { border: 1px solid #c9d1d9; padding: 0.25em 0.55em; vertical-align: top; text-align: left; }
th { background: #eef2f5; }
tbody tr:nth-child(even) td { background: #f8fafb; }
code, pre { font: 0.9em/1.35 "DejaVu Sans Mono", Menlo, Consolas, monospace; background: #f3f5f7; }
code { padding: 0 0.2em; overflow-wrap: anywhere; }
pre { padding: 0.6em 0.8em; overflow-x: auto; white-space: pre-wrap; overflow-wrap: anywhere; }
pre code { background: none; padding: 0; }
img { max-width: 100%; height: auto; }
a { color: #0b5cad; }
.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.cause { color: #5b6570; font-size: 0.86em; min-width: 10em; max-width: 18em; overflow-wrap: anywhere;
         white-space: normal; text-align: left; font-variant-numeric: normal; }
.status-graded { color: #1b6b33; } .status-partial { color: #8a5a00; }
.status-build_failed, .status-timeout, .status-limit, .status-error { color: #a12a2f; }
th.sortable { cursor: pointer; }
th[aria-sort="ascending"]::after { content: " \\25B2"; } th[aria-sort="descending"]::after { content: " \\25BC"; }
.facts td:first-child { font-weight: bold; white-space: nowrap; }
.note { color: #5b6570; }
"""


def escape(text) -> str:
    """Text for HTML (``&``, ``<``, ``>``, both quotes)."""
    return html.escape(str(text), quote=True)


def _safe_target(url: str, image: bool) -> bool:
    url = (url or "").strip()
    m = _SCHEME.match(url)
    if image:
        if m:
            return url.lower().startswith("data:image/")
        return not url.startswith("//")
    if m:
        return m.group(1).lower() in _SAFE_SCHEMES
    return True


@functools.lru_cache(maxsize=1)
def _markdown_class():
    import markdown
    from markdown.extensions import Extension
    from markdown.treeprocessors import Treeprocessor

    class _Targets(Treeprocessor):
        def run(self, root):
            images = getattr(self.md, "cw1_images", None) or {}
            for el in root.iter():
                if el.tag == "img" and el.get("src", "") in images:
                    el.set("src", images[el.get("src")])          # a picture beside the report, embedded
                if el.tag == "a" and not _safe_target(el.get("href", ""), image=False):
                    del el.attrib["href"]
                elif el.tag == "img" and not _safe_target(el.get("src", ""), image=True):
                    alt = el.get("alt", "")
                    el.attrib.clear()
                    el.tag = "span"
                    el.text = "[image not shown: %s]" % alt if alt else "[image not shown]"
            return None

    class _NoRawHtml(Extension):
        def extendMarkdown(self, md):
            md.preprocessors.deregister("html_block")
            md.inlinePatterns.deregister("html")
            md.inlinePatterns.deregister("entity")
            md.treeprocessors.register(_Targets(md), "cw1_safe_targets", 5)

    return markdown.Markdown, _NoRawHtml


def render_markdown(text: str, images: Optional[Dict[str, str]] = None) -> str:
    """The HTML of Markdown text (tables on; raw HTML as text; unsafe link and image targets
    dropped).  images: {relative path of an image in the text: the data: URL it is shown as}."""
    markdown_cls, no_raw = _markdown_class()
    md = markdown_cls(extensions=["tables", no_raw()], output_format="html")
    md.cw1_images = dict(images or {})
    return md.convert(str(text))


def html_page(title: str, body: str, policy: str = REPORT_POLICY, script: Optional[str] = None,
              css: str = CSS) -> str:
    """One self-contained page: the body (HTML), the inline CSS, the policy, and an inline script
    (the index's sorting) at the end of the body when given."""
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           '<meta http-equiv="Content-Security-Policy" content="%s">' % escape(policy),
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           "<title>%s</title>" % escape(title), "<style>%s</style>" % css, "</head>", "<body>",
           "<main>", body, "</main>"]
    if script:
        out.append("<script>%s</script>" % script)
    out += ["</body>", "</html>"]
    return "\n".join(out) + "\n"


def report_page(markdown_text: str, title: str, images: Optional[Dict[str, str]] = None) -> str:
    """A student's feedback page from their report's Markdown (what the feedback zip holds); the
    images beside the report (its pictures) embedded as data: URLs (``images``, as for
    :func:`render_markdown`), so the page stays one self-contained file."""
    return html_page(title, render_markdown(markdown_text, images))

"""Pages in a real headless browser, for the tests of the HTML outputs (Debian's ``chromium``).

:func:`require_chromium` gives the browser's path; without one the test is skipped, or fails
when ``CI`` is set (there the browser is on the package list and must be there).
:func:`dump_dom` loads a page from a file:// URL and returns the DOM after its scripts ran
(``--dump-dom``, with a virtual-time budget for them); ``script`` is appended to a copy of the
page beside it (so its relative links and images resolve the same) and may write what it
finds into the DOM for the test to read.  :func:`screenshot` writes a PNG of a page.  Every run
has a fresh, empty profile, no network use of its own (no background networking, component
updates, sync or first-run pages) and no GPU; nothing but file:// URLs is loaded.

Run as a program: ``python test/unit/browser.py PAGE.html SHOT.png [WIDTHxHEIGHT]`` writes a
screenshot.
"""
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

__all__ = ["find_chromium", "require_chromium", "dump_dom", "screenshot", "FLAGS"]

#: The flags of every run (and --headless, a fresh --user-data-dir).
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--no-first-run",
         "--disable-component-update", "--disable-sync", "--disable-extensions", "--disable-default-apps",
         "--no-default-browser-check", "--disable-dev-shm-usage", "--hide-scrollbars", "--mute-audio"]
_TIMEOUT = 120


def find_chromium():
    """The path of chromium (or chromium-browser), or None."""
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


def require_chromium():
    """The browser's path; pytest.skip without one, pytest.fail when CI is set."""
    import pytest
    path = find_chromium()
    if path is None:
        message = "chromium is not installed (Debian package chromium, on debian-packages.txt)"
        if os.environ.get("CI"):
            pytest.fail(message + "; CI is set, so it must be")
        pytest.skip(message)
    return path


def _run(args, budget_ms):
    exe = find_chromium()
    if exe is None:
        raise RuntimeError("chromium is not installed")
    with tempfile.TemporaryDirectory(prefix="cw1_chromium_") as profile:
        cmd = [exe, "--headless", "--user-data-dir=" + profile] + FLAGS + [
            "--virtual-time-budget=%d" % budget_ms] + args
        env = dict(os.environ, HOME=profile)
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=_TIMEOUT, env=env,
                              cwd=profile)
    if proc.returncode != 0:
        raise RuntimeError("chromium exited with %d: %s" % (proc.returncode, proc.stderr.decode("utf-8", "replace")[-2000:]))
    return proc.stdout.decode("utf-8", "replace")


def _with_script(page, script):
    """A copy of page beside it with script appended (before </body>); its path."""
    page = pathlib.Path(page)
    text = page.read_text(encoding="utf-8")
    tag = "<script>%s</script>" % script
    text = text.replace("</body>", tag + "</body>", 1) if "</body>" in text else text + tag
    fd, copy = tempfile.mkstemp(prefix=".test_", suffix=".html", dir=str(page.parent))
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(text)
    return copy


def dump_dom(page, script=None, budget_ms=5000):
    """The DOM (HTML text) of page (a file path) after its scripts, and script, ran."""
    path = _with_script(page, script) if script else str(page)
    try:
        return _run(["--dump-dom", pathlib.Path(path).resolve().as_uri()], budget_ms)
    finally:
        if script:
            os.unlink(path)


def screenshot(page, png, size=(1280, 1500), budget_ms=3000):
    """Write a PNG of page (a file path) at size (width, height in pixels) to png."""
    png = os.path.abspath(png)
    _run(["--window-size=%d,%d" % size, "--screenshot=" + png, pathlib.Path(page).resolve().as_uri()], budget_ms)
    if not os.path.isfile(png):
        raise RuntimeError("chromium wrote no screenshot %s" % png)
    return png


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        print("usage: browser.py PAGE.html SHOT.png [WIDTHxHEIGHT]", file=sys.stderr)
        sys.exit(2)
    w, h = (int(v) for v in (sys.argv[3] if len(sys.argv) == 4 else "1280x1500").split("x"))
    print(screenshot(sys.argv[1], sys.argv[2], (w, h)))

"""README.md and docs/*.md: links, size, and the code blocks they show.

* Every relative link and picture of README.md and docs/*.md resolves: the file
  (or folder) is in the repository, outside the folders git ignores, and a
  `#anchor` names a heading of the target page by GitHub's rule.
* README.md stays the front door: at most 300 lines and 24 KB.
* Every bash/sh/console/python block carries a marker comment on the line
  before it (`<!-- cw1-run: shell | python | master [bg=N,M] | no (reason) -->`,
  described in docs/testing.md), and the block is run so: in a fresh copy of the
  repository, with the environment of env.sh built from an empty one, and for
  `master` against a roscore this test starts on a free port.  Expected output
  is written as `#   text` comment lines after a command.
* The generated blocks of docs/ are well formed, and scripts/make_docs.py
  renders benchmark JSON into them while keeping the prose around them.
"""
import importlib.util
import json
import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
import time
import unicodedata
import xmlrpc.client
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PAGES = [REPO / "README.md"] + sorted((REPO / "docs").glob("*.md"))
IGNORED_TOP = {".git", ".venv", "build", "demo", "bench", ".pytest_cache", ".hypothesis"}
RUN_LANGS = {"bash", "sh", "shell", "console", "python", "python3"}
MARKER = re.compile(r"^<!-- cw1-run: *(shell|python|master|no)\b(.*?) *-->\s*$")
COMMAND_TIMEOUT = 60.0      # one try of one command
RETRY_WINDOW = 90.0         # a command after a background one: retried this long


# ------------------------------------------------------------------ markdown

def fenced_blocks(text):
    """[(first line number of the fence (1-based), info string, body lines, line before)]."""
    blocks, lines = [], text.split("\n")
    i = 0
    while i < len(lines):
        m = re.match(r"^(```+|~~~+)\s*(\S*)", lines[i])
        if m:
            fence, info, start = m.group(1), m.group(2), i
            j = i + 1
            while j < len(lines) and not lines[j].startswith(fence):
                j += 1
            k = start - 1
            while k >= 0 and not lines[k].strip():
                k -= 1
            blocks.append((start + 1, info.lower(), lines[start + 1:j],
                           lines[k] if k >= 0 else ""))
            i = j + 1
        else:
            i += 1
    return blocks


def prose_lines(text):
    """The lines outside fenced code blocks, as (line number, text)."""
    out, fence = [], None
    for n, line in enumerate(text.split("\n"), 1):
        m = re.match(r"^(```+|~~~+)", line)
        if fence:
            if line.startswith(fence):
                fence = None
            continue
        if m:
            fence = m.group(1)
            continue
        out.append((n, line))
    return out


def github_slug(heading):
    """The anchor GitHub gives a heading (before de-duplication)."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)       # links -> their text
    text = re.sub(r"<[^>]+>", "", text).replace("`", "").replace("*", "")
    text = text.strip().lower()
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LNM")
    return kept.replace(" ", "-")


def anchors(path):
    seen, out = {}, set()
    for _, line in prose_lines(path.read_text()):
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        slug = github_slug(m.group(1))
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def links(path):
    """(line number, target) of every inline link and picture outside code."""
    out = []
    for n, line in prose_lines(path.read_text()):
        line = re.sub(r"`[^`]*`", "", line)                     # inline code is not a link
        for m in re.finditer(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)", line):
            out.append((n, m.group(1)))
        for m in re.finditer(r"<img\s[^>]*src=\"([^\"]+)\"", line):
            out.append((n, m.group(1)))
    return out


def page_id(path):
    return str(path.relative_to(REPO))


# --------------------------------------------------------------------- links

@pytest.mark.parametrize("page", PAGES, ids=page_id)
def test_relative_links_resolve(page):
    problems = []
    for n, target in links(page):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):           # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        dest = (page.parent / file_part).resolve() if file_part else page
        where = f"{page_id(page)}:{n}: {target}"
        try:
            rel = dest.relative_to(REPO)
        except ValueError:
            problems.append(f"{where}: outside the repository")
            continue
        if rel.parts and rel.parts[0] in IGNORED_TOP:
            problems.append(f"{where}: in {rel.parts[0]}/, which git ignores")
            continue
        if not dest.exists():
            problems.append(f"{where}: no such file")
            continue
        if anchor:
            if dest.suffix != ".md":
                problems.append(f"{where}: anchor into a file that is not Markdown")
            elif anchor not in anchors(dest):
                problems.append(f"{where}: no heading with anchor #{anchor} in {rel}")
    assert not problems, "\n".join(problems)


def test_anchor_rule():
    """The slug function follows GitHub's rule on the kinds of headings the pages use."""
    assert github_slug("Rotation services (coursework Q4): `cw1q4_node.py`") == \
        "rotation-services-coursework-q4-cw1q4_nodepy"
    assert github_slug("5b: the simplified arm (coursework figure)") == \
        "5b-the-simplified-arm-coursework-figure"
    assert github_slug("Deriving DH parameters from a URDF") == "deriving-dh-parameters-from-a-urdf"
    assert github_slug("Part 1 - /joint_states at 1000 Hz") == "part-1---joint_states-at-1000-hz"
    assert github_slug("Skip rules: bad input and time") == "skip-rules-bad-input-and-time"


def test_link_checker_finds_broken_links(tmp_path):
    """The checker itself fails on a missing file and a missing anchor."""
    page = REPO / "docs" / "rotations.md"
    assert "accuracy" in anchors(page)
    assert "no-such-heading" not in anchors(page)
    fake = tmp_path / "x.md"
    fake.write_text("[a](nothere.md) `[b](inline-code.md)`\n```\n[c](in-block.md)\n```\n")
    assert links(fake) == [(1, "nothere.md")]


# ---------------------------------------------------------------------- size

def test_readme_is_short():
    data = (REPO / "README.md").read_bytes()
    lines = data.count(b"\n")
    assert lines <= 300, f"README.md has {lines} lines (at most 300)"
    assert len(data) <= 24 * 1024, f"README.md has {len(data)} bytes (at most 24 KB)"


# ------------------------------------------------------------------ snippets

def all_blocks():
    for page in PAGES:
        for line, info, body, before in fenced_blocks(page.read_text()):
            if info in RUN_LANGS:
                yield pytest.param(page, line, info, body, before,
                                   id=f"{page_id(page)}:{line}")


BLOCKS = list(all_blocks())


def parse_marker(before):
    m = MARKER.match(before.strip())
    if not m:
        return None, None
    return m.group(1), m.group(2).strip()


def test_every_runnable_block_is_marked():
    problems = []
    for p in BLOCKS:
        page, line, info, body, before = p.values
        kind, rest = parse_marker(before)
        where = f"{page_id(page)}:{line}"
        if kind is None:
            problems.append(f"{where}: ```{info} block without a <!-- cw1-run: ... --> marker")
        elif kind == "no" and not re.fullmatch(r"\(.+\)", rest):
            problems.append(f"{where}: cw1-run: no needs a reason in parentheses")
        elif kind == "python" and info not in ("python", "python3"):
            problems.append(f"{where}: cw1-run: python on a ```{info} block")
        elif kind in ("shell", "master") and info not in ("bash", "sh", "shell", "console"):
            problems.append(f"{where}: cw1-run: {kind} on a ```{info} block")
        elif kind == "master" and rest and not re.fullmatch(r"bg=\d+(,\d+)*", rest):
            problems.append(f"{where}: bad master options {rest!r}")
    assert not problems, "\n".join(problems)


def split_commands(body):
    """[(command text, [expected output lines])] of a shell block.

    A command is a line plus its continuation lines (a trailing backslash or
    an open quote); a comment line `#   text` right after it is expected
    output; other comment lines and blank lines are skipped.
    """
    cmds, cur = [], None
    for line in body:
        if cur is not None:
            cur += "\n" + line
            if not _incomplete(cur):
                cmds.append([cur, []])
                cur = None
            continue
        stripped = line.strip()
        if not stripped:
            continue
        m = re.match(r"^#   (.*\S)", line)
        if m and cmds:
            cmds[-1][1].append(m.group(1))
            continue
        if stripped.startswith("#"):
            continue
        if _incomplete(line):
            cur = line
        else:
            cmds.append([line, []])
    assert cur is None, f"unfinished command: {cur}"
    return [tuple(c) for c in cmds]


def _incomplete(text):
    if text.rstrip().endswith("\\"):
        return True
    try:
        shlex.split(text, comments=True)
    except ValueError:
        return True
    return False


NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![\w])")


def _tolerance(literal):
    mant, _, exp = literal.lower().lstrip("+-").partition("e")
    digits = mant.replace(".", "").lstrip("0")
    if len(digits) >= 10:
        return 1e-14 * max(1.0, abs(float(literal)))
    decimals = len(mant.partition(".")[2])
    return 0.5 * 10.0 ** (-(decimals - int(exp or 0))) * 1.000001


def expected_ok(expected, rc, output):
    """None when the output matches the expected lines, else why not."""
    flat = " ".join(output.split())
    if not expected:
        return None if rc == 0 else f"exit status {rc}"
    for e in expected:
        text = re.split(r"\s{2,}\(", e, maxsplit=1)[0].strip()
        if text.startswith("ERROR"):
            if rc == 0:
                return f"expected a failure ({text}), got exit status 0"
            if " ".join(text.split()) not in flat:
                return f"expected {text!r} in the output"
            continue
        if rc != 0:
            return f"exit status {rc}"
        want = NUMBER.findall(text)
        if not want:
            if " ".join(text.split()) not in flat:
                return f"expected {text!r} in the output"
            continue
        have = [float(x) for x in NUMBER.findall(output)]
        k = 0
        for lit in want:
            v, tol = float(lit), _tolerance(lit)
            while k < len(have) and abs(have[k] - v) > tol:
                k += 1
            if k == len(have):
                return f"expected the numbers {want} (in this order) in the output; {lit} missing"
            k += 1
    return None


def test_expected_output_rules():
    """The matcher accepts what the pages show and rejects a changed figure."""
    out = "x: \n  data: 0.0\ny: \n  data: 1.5707963267948966\nz: \n  data: 0.0\n"
    assert expected_ok(["x: {data: 0.0}  y: {data: 1.5707963267948966}  z: {data: 0.0}  "
                        "(gimbal lock: pitch 90°)"], 0, out) is None
    assert expected_ok(["y: {data: 1.5707963267948}"], 0, out) is not None
    assert expected_ok(["- Translation: [0.032, 0.002, 0.620]"], 0,
                       "At time 1.5\n- Translation: [0.032, 0.002, 0.620]\n") is None
    assert expected_ok(["- Translation: [0.032, 0.002, 0.630]"], 0,
                       "- Translation: [0.032, 0.002, 0.620]\n") is not None
    assert expected_ok(["ERROR: quaternion has zero norm"], 1,
                       "ERROR: quaternion has   zero norm") is None
    assert expected_ok(["ERROR: quaternion has zero norm"], 0, "ERROR: quaternion has zero norm")
    assert expected_ok(["OK: within 1.0e-09"], 0, "OK: within 1.0e-09") is None
    assert split_commands(['a "b', 'c"  # x', "#   out", "# note", "d \\", "  e"]) == \
        [('a "b\nc"  # x', ["out"]), ("d \\\n  e", [])]


@pytest.fixture(scope="module")
def sandbox(tmp_path_factory):
    """A copy of the repository and the environment env.sh gives in it, from an empty one."""
    root = tmp_path_factory.mktemp("docs_snippets")
    copy = root / "repo"
    def ignore(folder, names):
        top = Path(folder) == REPO
        return [n for n in names if n == "__pycache__" or (top and n in IGNORED_TOP)]
    shutil.copytree(REPO, copy, symlinks=True, ignore=ignore)
    for name in (".venv", "build"):
        if (REPO / name).exists():
            os.symlink(REPO / name, copy / name)
    home = root / "home"
    home.mkdir()
    base = {"HOME": str(home), "PATH": "/usr/local/bin:/usr/bin:/bin"}
    if os.environ.get("CW1_WS"):           # a workspace built elsewhere (make build WS=...)
        base["CW1_WS"] = os.environ["CW1_WS"]
    probe = subprocess.run(["bash", "-c", ". ./env.sh >/dev/null && env -0"], cwd=copy,
                           env=base, capture_output=True, timeout=60)
    assert probe.returncode == 0, ("env.sh failed (run make setup first): "
                                   + probe.stderr.decode(errors="replace"))
    env = dict(kv.split("=", 1) for kv in probe.stdout.decode().split("\0") if "=" in kv)
    env["ROS_HOME"] = str(root / "ros_home")
    env.pop("DISPLAY", None)
    return copy, env


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc, grace=15.0):
    if proc.poll() is not None:
        return
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=grace)
            return
        except subprocess.TimeoutExpired:
            continue


def _run(cmd, cwd, env, timeout=COMMAND_TIMEOUT):
    """(exit status, stdout + stderr) of one shell command in its own process group."""
    proc = subprocess.Popen(["bash", "-c", cmd], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        _stop(proc, grace=5.0)
        out, _ = proc.communicate()
        return 124, out.decode(errors="replace") + f"\n[timed out after {timeout:.0f} s]"
    return proc.returncode, out.decode(errors="replace")


def run_master_block(body, options, cwd, env, logdir):
    port = _free_port()
    env = dict(env, ROS_MASTER_URI=f"http://127.0.0.1:{port}")
    bg = {int(x) for x in re.findall(r"\d+", options)}
    procs = []
    logs = []
    try:
        core_log = open(logdir / "roscore.log", "wb")
        procs.append(subprocess.Popen(["roscore", "-p", str(port)], cwd=cwd, env=env,
                                      stdout=core_log, stderr=subprocess.STDOUT,
                                      start_new_session=True))
        master = xmlrpc.client.ServerProxy(env["ROS_MASTER_URI"])
        deadline = time.monotonic() + 30
        while True:
            try:
                master.getPid("/cw1_test_docs")
                break
            except OSError:
                assert procs[0].poll() is None, "roscore exited"
                assert time.monotonic() < deadline, "roscore did not come up in 30 s"
                time.sleep(0.1)
        started_bg = False
        for i, (cmd, expected) in enumerate(split_commands(body), 1):
            if i in bg:
                log = logdir / f"command{i}.log"
                logs.append(log)
                procs.append(subprocess.Popen(["bash", "-c", cmd], cwd=cwd, env=env,
                                              stdout=open(log, "wb"), stderr=subprocess.STDOUT,
                                              start_new_session=True))
                started_bg = True
                continue
            deadline = time.monotonic() + (RETRY_WINDOW if started_bg else 0)
            while True:
                rc, out = _run(cmd, cwd, env)
                why = expected_ok(expected, rc, out)
                if why is None or time.monotonic() > deadline:
                    break
                time.sleep(0.5)
            if why:
                bg_logs = "\n".join(f"--- {p.name}:\n{p.read_text(errors='replace')[-3000:]}"
                                    for p in logs)
                pytest.fail(f"command {i}: {cmd}\n{why}\n--- output:\n{out[-3000:]}\n{bg_logs}")
    finally:
        for p in reversed(procs):
            _stop(p)


@pytest.mark.parametrize("page,line,info,body,before", BLOCKS)
def test_block_runs(page, line, info, body, before, sandbox, tmp_path):
    kind, rest = parse_marker(before)
    if kind is None:
        pytest.fail("no cw1-run marker (see test_every_runnable_block_is_marked)")
    if kind == "no":
        pytest.skip(f"marked not to run: {rest}")
    cwd, env = sandbox
    if kind == "python":
        script = tmp_path / "block.py"
        script.write_text("\n".join(body) + "\n")
        rc, out = _run(f"python {shlex.quote(str(script))}", cwd, env, timeout=120)
        assert rc == 0, out[-4000:]
    elif kind == "shell":
        for cmd, expected in split_commands(body):
            rc, out = _run(cmd if cmd.startswith("source ") else f"set -e\n{cmd}", cwd, env,
                           timeout=120)
            why = expected_ok(expected, rc, out)
            assert why is None, f"{cmd}\n{why}\n--- output:\n{out[-4000:]}"
    else:
        run_master_block(body, rest, cwd, env, tmp_path)


# ------------------------------------------------------------ generated docs

def _make_docs():
    spec = importlib.util.spec_from_file_location("make_docs", REPO / "scripts" / "make_docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_generated_blocks_are_well_formed():
    """Every block names a benchmark that exists; each benchmark on a page has one block
    that lists no parts (where its new tables appear)."""
    md = _make_docs()
    for page in sorted((REPO / "docs").glob("*.md")):
        blocks = md.find_blocks(page.read_text().split("\n"), page.name)
        names = {b.name for b in blocks}
        for name in names:
            assert (REPO / "scripts" / "bench" / f"{name}.py").is_file(), (page.name, name)
            catch_all = [b for b in blocks if b.name == name and not b.keys]
            assert len(catch_all) == 1, f"{page.name}: {name} needs one block without parts"
    perf = md.find_blocks((REPO / "docs" / "performance.md").read_text().split("\n"), "p")
    assert {b.name for b in perf} == {p.stem for p in (REPO / "scripts" / "bench").glob(
        "bench_*.py")}


def test_make_docs_renders_json_between_markers(tmp_path):
    md = _make_docs()
    docs, bench, demo = tmp_path / "docs", tmp_path / "bench", tmp_path / "demo"
    for d in (docs, bench, demo):
        d.mkdir()
    page = docs / "perf.md"
    page.write_text("# Perf\n\nProse before.\n\n"
                    "<!-- BEGIN GENERATED: bench_x Part 2 -->\nold two\n<!-- END GENERATED -->\n\n"
                    "Prose between.\n\n"
                    "<!-- BEGIN GENERATED: bench_x -->\nold rest\n<!-- END GENERATED -->\n\n"
                    "<!-- BEGIN GENERATED: bench_missing -->\nkept as it is\n<!-- END GENERATED -->\n"
                    "Prose after.\n")
    tables = [{"title": "Part 1 - first", "columns": ["a", "bb"], "rows": [["1", "22"]],
               "note": "note one"},
              {"title": "Part 2 - second", "columns": ["c"], "rows": [["3.5"]], "note": None},
              {"title": "Part 9 - added later", "columns": ["d"], "rows": [["7"]], "note": None}]
    payload = {"machine": {"cores": 2, "cpu": "Test CPU", "kernel": "6.1", "python": "3.11.2",
                           "numpy": "1.24.2", "scipy": "1.10.1", "date": "2026-01-02 03:04 UTC",
                           "load_average_1min_at_start": 0.25},
               "quick": True, "tables": tables}
    (bench / "bench_x.json").write_text(json.dumps(payload))
    (bench / "bench_x_plot.png").write_bytes(b"\x89PNG fake")
    (demo / "rviz.png").write_bytes(b"\x89PNG rviz")
    args = ["--bench-dir", str(bench), "--docs-dir", str(docs), "--demo-dir", str(demo)]

    before = page.read_text()
    assert md.main(args) == 0                          # a --quick run is not rendered ...
    assert "old two" in page.read_text() and "old rest" in page.read_text()
    assert (docs / "demo_rviz.png").read_bytes() == b"\x89PNG rviz"   # ... the pictures are

    assert md.main(args + ["--allow-quick", "--check"]) == 1
    assert page.read_text() == before                  # --check writes nothing
    assert md.main(args + ["--allow-quick"]) == 0
    text = page.read_text()
    assert md.main(args + ["--allow-quick", "--check"]) == 0      # idempotent
    first, rest = text.split("Prose between.")
    assert "Prose before." in first and "old two" not in first
    assert "### Part 2 - second" in first and "Part 1 - first" not in first
    assert "| c   |" in first and "| 3.5 |" in first
    assert "2026-01-02 03:04 UTC" in first and "Test CPU" in first and "--quick" in first
    assert "old rest" not in rest
    assert rest.index("### Part 1 - first") < rest.index("### Part 9 - added later")
    assert "| a | bb |" in rest and "| 1 | 22 |" in rest and "note one" in rest
    assert "Part 2 - second" not in rest
    assert "![bench_x_plot (bench_x.json)](bench_x_plot.png)" in rest
    assert (docs / "bench_x_plot.png").read_bytes() == b"\x89PNG fake"
    assert "kept as it is" in rest and rest.rstrip().endswith("Prose after.")

    page.write_text("<!-- BEGIN GENERATED: bench_x -->\nno end\n")
    assert md.main(args) == 2

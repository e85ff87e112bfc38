"""The cohort grader's sandbox reads what the grading needs wherever the marker keeps it.

As root the sandbox runs as the user nobody, who cannot enter a folder of mode 0700 (a checkout
in /root, the usual place on a fresh machine).  The package, its workspace and the venv must be
readable in the sandbox all the same, and nothing else of that folder.  Run as a plain user the
same test checks the plain bind.  Needs bubblewrap and user namespaces, as the grader does.
"""
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from cw1_ros.cohort import sandbox


@pytest.fixture
def base():
    """A folder in /tmp that the user nobody can enter (pytest's own tmp_path is private to root)."""
    path = tempfile.mkdtemp(prefix="cw1_sandbox_test_", dir="/tmp")
    os.chmod(path, 0o755)
    yield Path(path)
    for here, dirs, _ in os.walk(path):
        for d in dirs:
            os.chmod(os.path.join(here, d), 0o755)
    shutil.rmtree(path)


@pytest.fixture
def private_tree(base):
    """<base>/private (0700) holding needed/data.txt and secret.txt (both 0644), and <base>/ws."""
    private = base / "private"
    (private / "needed").mkdir(parents=True)
    (private / "needed" / "data.txt").write_text("needed\n")
    (private / "secret.txt").write_text("secret\n")
    os.chmod(private / "needed", 0o755)
    os.chmod(private, 0o700)
    workspace = base / "ws"
    workspace.mkdir()
    os.chmod(workspace, 0o755)
    return private, workspace


def _run(runner, workspace, script):
    runner.prepare(str(workspace))
    log = workspace.parent / "log.txt"
    result = runner.run(["/bin/sh", "-c", script], str(workspace), {"PATH": sandbox.CLEAN_PATH}, str(log), 30)
    return result, log.read_text()


def test_a_needed_folder_behind_a_private_one_is_readable(private_tree):
    private, workspace = private_tree
    runner = sandbox.Runner(need=[str(private / "needed")], hide=[str(private)])
    try:
        runner.probe()
    except sandbox.SandboxUnavailable as exc:
        pytest.fail("the sandbox cannot be made here: %s" % exc)
    script = ('id -u; cat %s; cat %s 2>/dev/null || echo "no secret"; echo written > in_workspace'
              % (private / "needed" / "data.txt", private / "secret.txt"))
    result, out = _run(runner, workspace, script)
    assert result.returncode == 0, out
    lines = out.splitlines()
    assert lines[0] == ("65534" if os.geteuid() == 0 else str(os.geteuid())), out
    assert lines[1:] == ["needed", "no secret"], out
    assert (workspace / "in_workspace").read_text() == "written\n"


def _fake_bwrap(base, body):
    """A stand-in for bwrap: a shell script of ``body`` that nobody can run."""
    program = base / "bwrap"
    program.write_text("#!/bin/sh\n" + body)
    os.chmod(program, 0o755)
    return str(program)


@pytest.mark.parametrize("message, blames_namespaces", [
    ("bwrap: No permissions to create new namespace, likely because the kernel does not allow "
     "non-privileged user namespaces.", True),
    ("bwrap: Can't find source path /root/cw1: Permission denied", False),
])
def test_the_probe_blames_user_namespaces_only_when_bubblewrap_does(base, message, blames_namespaces):
    runner = sandbox.Runner(bwrap=_fake_bwrap(base, "echo %s >&2\nexit 1\n" % shlex.quote(message)))
    with pytest.raises(sandbox.SandboxUnavailable, match="bubblewrap cannot make the sandbox here") as info:
        runner.probe()
    text = str(info.value)
    assert message.split(":", 1)[1].strip().split(",")[0] in text, text
    assert ("needs user namespaces" in text) == blames_namespaces, text
    assert text.endswith("or give --no-sandbox to run student code with your own privileges"), text


def test_a_bubblewrap_without_sized_tmpfs_gets_none(base):
    """bubblewrap before 0.7 (Ubuntu 20.04 and 22.04) has no --size: the tmpfs mounts go without it."""
    program = _fake_bwrap(base, "printf 'usage: bwrap [OPTIONS...]\\n    --tmpfs DEST   Mount new tmpfs on DEST\\n'\n")
    old = sandbox.Runner(bwrap=program).command(["true"], str(base))
    assert "--tmpfs" in old and "--size" not in old, old
    new = sandbox.Runner().command(["true"], str(base))
    assert "--size" in new, "this machine's bubblewrap (Debian 12/13: 0.8 and newer) sizes its tmpfs mounts"


if __name__ == "__main__":
    sys.exit(subprocess.call([sys.executable, "-m", "pytest", "-q", __file__]))

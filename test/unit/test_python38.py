"""The library, the nodes and the tools keep to Python 3.8 (ROS Noetic on Ubuntu 20.04).

vermin (pinned in requirements.txt) reads every Python file of cw1/, src/ and scripts/ (the
benchmarks included) and names any language feature, module or member that needs a newer Python
than 3.8 (``str.removeprefix``, ``dict | dict``, ``Path.is_relative_to``,
``tracemalloc.reset_peak``, ...).  numpy 1.17's API is kept by review, not by this test.
"""
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def test_python_3_8_is_enough():
    try:
        import vermin  # noqa: F401
    except ImportError:
        pytest.fail("vermin is not installed: run make setup (it is in requirements.txt)")
    proc = subprocess.run([sys.executable, "-c", "import sys, vermin; sys.argv[0] = 'vermin'; sys.exit(vermin.main())",
                           "-t=3.8-", "--no-tips", "--violations",
                           "--no-parse-comments", "cw1", "src", "scripts"],
                          cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, "vermin: code that needs a Python newer than 3.8:\n" + proc.stdout + proc.stderr
    assert "Target versions not met" not in proc.stdout, proc.stdout


def test_vermin_finds_what_python_3_8_lacks(tmp_path):
    """The check itself: Python 3.9 members in a file make it fail."""
    (tmp_path / "new.py").write_text("import tracemalloc\n'ab'.removeprefix('a')\ntracemalloc.reset_peak()\n")
    proc = subprocess.run([sys.executable, "-c", "import sys, vermin; sys.argv[0] = 'vermin'; sys.exit(vermin.main())",
                           "-t=3.8-", "--no-tips", "--violations", "--no-parse-comments", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "removeprefix" in proc.stdout and "reset_peak" in proc.stdout

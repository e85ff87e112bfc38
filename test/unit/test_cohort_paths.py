"""The cohort grader finds this package's own folder through the links of a catkin workspace.

`make setup`'s workspace holds the package as a folder of links (build/catkin_ws/src/cw1/*), and
a sourced devel space imports cw1_ros through them.  The sandbox binds back only the folders the
grading needs under the ones it hides (/tmp, HOME): the package's folder must be the real one,
or in a checkout under /tmp every link points at nothing inside the sandbox.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_package_root_is_the_real_folder_through_links(tmp_path):
    tree = tmp_path / "ws" / "src" / "cw1"
    tree.mkdir(parents=True)
    for entry in ("package.xml", "src", "cw1", "scripts"):
        os.symlink(REPO / entry, tree / entry)
    code = ("import json; from cw1_ros.cohort import cli, sandbox; need = cli._needed_paths(%r); "
            "print(json.dumps([cli._package_root(), need, sandbox.Runner(need=need + [%r]).needed]))"
            % (str(tree / "scripts" / "check_submission.py"), str(tree / "scripts")))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=str(tmp_path),
                         env={"PATH": os.environ.get("PATH", "/usr/bin:/bin"),
                              "PYTHONPATH": os.pathsep.join([str(tree / "src"), str(tree)])})
    assert out.returncode == 0, out.stderr
    root, need, bound = json.loads(out.stdout)
    assert root == str(REPO)
    assert str(REPO) in need and str(REPO / "scripts") in need
    # what the sandbox binds back: real paths only (a bind onto a path through a link fails)
    assert bound and all(os.path.realpath(p) == p for p in bound), bound

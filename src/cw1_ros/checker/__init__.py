"""check_submission: grade a coursework-1 submission's running nodes against the reference.

What is right is decided by :mod:`cw1.checking` (no ROS); this package talks to the master:

* :mod:`.cli`: the command line, a frozen :class:`~.cli.Options`, ``main``;
* :mod:`.session`: one check from start to end (start the submission, find its parts, grade
  them, stop everything);
* :mod:`.processes`: the started commands, their environment, logs and process trees;
* :mod:`.q4`: the rotation services (found by name or by srv type, asked the cases);
* :mod:`.tf`, :mod:`.q5`, :mod:`.robust`: the joint states sent, the frames recorded, frame
  sets and their kinematics, the robustness rows;
* :mod:`.report`: the table, JUnit, Markdown and JSON (free of ROS);
* :mod:`.version`: the checker's version (no ROS).

The manual page is docs/checking.md.  Importing this package imports no ROS module.
"""

__all__ = ["main", "parse_args"]


def main(argv=None):
    """The check_submission.py program; returns the exit status (see :mod:`.cli`)."""
    from .cli import main as _main
    return _main(argv)


def parse_args(argv=None):
    """The Options of a command line (see :func:`.cli.parse_args`)."""
    from .cli import parse_args as _parse
    return _parse(argv)

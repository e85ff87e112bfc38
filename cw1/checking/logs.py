"""What a process's log says went wrong (placeholder: first lines of the interface)."""
import os
import re
import signal

__all__ = ["read_log", "first_error", "callback_errors", "describe_exit"]


def read_log(path, head=65536, tail=65536):
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        if size <= head + tail:
            return fh.read().decode("utf-8", "replace")
        a = fh.read(head)
        fh.seek(size - tail)
        b = fh.read(tail)
    return (a + b"\n[... %d bytes skipped ...]\n" % (size - head - tail) + b).decode("utf-8", "replace")


def first_error(text):
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if re.match(r"^\w+(Error|Exception):", line) or "No such file or directory" in line:
            return line.strip()
    return ""


def callback_errors(text):
    return None


def describe_exit(returncode):
    if returncode is None:
        return "still running"
    if returncode < 0:
        try:
            return "killed by %s" % signal.Signals(-returncode).name
        except ValueError:
            return "killed by signal %d" % -returncode
    return "exit status %d" % returncode

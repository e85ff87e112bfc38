"""What the parts of the checker share: the master, polling, services, nodes and their processes."""
import os
import time
import xmlrpc.client

__all__ = ["NODE_NAME", "CannotCheck", "Interrupted", "poll", "master", "master_online", "system_state",
           "service_type", "package_path", "node_pid", "node_program", "ignored_node"]

NODE_NAME = "check_submission"


class CannotCheck(Exception):
    """The checker cannot check (exit status 2); the message is the reason."""


class Interrupted(BaseException):
    """SIGINT, SIGTERM or SIGHUP reached the checker: stop, clean up, report what is done."""


def poll(condition, timeout, period=0.05):
    """condition() until it is true or ``timeout`` s have passed; its last value."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value or time.monotonic() >= deadline:
            return value
        time.sleep(period)


def master():
    import rosgraph
    return rosgraph.Master("/" + NODE_NAME)


def master_online():
    import rosgraph
    return rosgraph.is_master_online()


def system_state():
    """(publishers, subscribers, services) as the master reports them, each {name: [nodes]};
    three empty dicts when the master does not answer."""
    try:
        pubs, subs, srvs = master().getSystemState()
    except Exception:       # the master went away, or a socket error
        return {}, {}, {}
    return ({t: list(n) for t, n in pubs}, {t: list(n) for t, n in subs}, {s: list(n) for s, n in srvs})


def service_type(name):
    """The srv type of an advertised service ("cw1q4_srv/quat2zyx"), or None."""
    import rosservice
    try:
        return rosservice.get_service_type(name)
    except Exception:       # rosservice raises its own errors for a vanished node
        return None


def package_path():
    """The cw1 package directory (installed share/cw1 or the source tree)."""
    here = os.path.dirname(os.path.abspath(__file__))
    tree = os.path.dirname(os.path.dirname(os.path.dirname(here)))
    if os.path.isfile(os.path.join(tree, "package.xml")) and os.path.isdir(os.path.join(tree, "data")):
        return tree
    try:
        import rospkg
        return rospkg.RosPack().get_path("cw1")
    except Exception:       # rospkg missing or cw1 not on ROS_PACKAGE_PATH
        return tree


def node_pid(node):
    """The PID a node reports (its slave API's getPid), or None."""
    try:
        uri = master().lookupNode(node)
        code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/" + NODE_NAME)
    except Exception:       # not registered, or its API does not answer
        return None
    return int(pid) if code == 1 else None


def node_program(node):
    """The program a node runs: the base name of its script (a ``.py`` among its command
    line words) or of its executable; "" when unknown."""
    pid = node_pid(node)
    if pid is None:
        return ""
    try:
        with open("/proc/%d/cmdline" % pid, "rb") as fh:
            words = [w.decode("utf-8", "replace") for w in fh.read().split(b"\0") if w]
    except OSError:
        return ""
    for w in words:
        if w.endswith(".py"):
            return os.path.basename(w)
    return os.path.basename(words[0]) if words else ""


def ignored_node(node):
    """True for nodes that are never the submission's: the master's rosout, this checker."""
    name = node.lstrip("/")
    return name == "rosout" or name.startswith(NODE_NAME)

"""cw1_ros.node: a node's SIGINT/SIGTERM starts rospy's shutdown in a thread of its own, once.

rospy's own handler runs the shutdown in the interrupted main thread, whose call to the master
(a log line's parameter lookup) holds the lock the shutdown's own calls wait for: the node hung,
about one SIGINT in fifteen right after it came up (what made check_self's SIGTERM test fail at
times).  Here the shutdown is a stand-in that blocks on such a lock, held by the test as the
interrupted call would hold it: the handler must return at once, and the shutdown complete once
the lock is free.
"""
import signal
import threading

import pytest

rospy = pytest.importorskip("rospy")

from cw1_ros import node  # noqa: E402


def test_the_handler_does_not_run_the_shutdown_in_the_interrupted_thread(monkeypatch):
    master_call = threading.Lock()
    done, calls = threading.Event(), []

    def shutdown(reason):                  # like rospy.signal_shutdown: calls the master, under its lock
        calls.append((reason, threading.current_thread().name))
        if master_call.acquire(timeout=5):   # run in the interrupted thread it would wait for ever
            master_call.release()
            done.set()

    monkeypatch.setattr(rospy, "signal_shutdown", shutdown)
    monkeypatch.setattr(node, "_started", threading.Lock())
    with master_call:                      # the main thread is inside a call to the master
        node.shutdown_on_signal(signal.SIGINT)
        node.shutdown_on_signal(signal.SIGTERM)          # a second signal starts nothing more
        assert not done.is_set()
    assert done.wait(10)
    assert calls == [("signal-%d" % signal.SIGINT, "rospy-shutdown")]
    for t in threading.enumerate():
        if t.name == "rospy-shutdown":
            assert not t.daemon            # the interpreter waits for it: the node unregisters before it exits
            t.join(10)


def test_init_node_turns_rospys_handler_off_and_installs_its_own(monkeypatch):
    seen = {}
    monkeypatch.setattr(rospy, "init_node", lambda name, **kw: seen.update(name=name, **kw))
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        node.init_node("fkine_5b", anonymous=False)
        assert seen == {"name": "fkine_5b", "disable_signals": True, "anonymous": False}
        assert signal.getsignal(signal.SIGINT) is node.shutdown_on_signal
        assert signal.getsignal(signal.SIGTERM) is node.shutdown_on_signal
    finally:
        for s, h in previous.items():
            signal.signal(s, h)

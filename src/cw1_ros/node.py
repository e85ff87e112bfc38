"""Starting a node of this package: rospy's init_node with a signal handling that cannot hang.

rospy's own SIGINT/SIGTERM handler runs rospy.signal_shutdown in the main thread, where the
signal interrupts whatever the thread was doing; when that is a call to the master (a log line
asks it for a parameter; a subscriber registers), the shutdown's own calls to the master wait for
the lock the interrupted call holds, and the node hangs instead of unregistering and ending (seen
as about one SIGINT in fifteen right after a node came up).  :func:`init_node` turns rospy's
handler off and installs one that starts the shutdown in a thread of its own: the interrupted
call completes, the shutdown unregisters from the master, and ``rospy.spin()`` returns.
"""
from __future__ import annotations

import signal
import threading

import rospy

__all__ = ["init_node", "shutdown_on_signal"]

_started = threading.Lock()


def shutdown_on_signal(signum, frame=None):
    """A SIGINT/SIGTERM handler: rospy.signal_shutdown in a (non-daemon) thread, once."""
    if _started.acquire(blocking=False):
        threading.Thread(target=rospy.signal_shutdown, args=("signal-%d" % signum,),
                         name="rospy-shutdown").start()


def init_node(name: str, **kwargs):
    """rospy.init_node(name, **kwargs) with :func:`shutdown_on_signal` as the node's SIGINT and
    SIGTERM handler (rospy's own turned off: ``disable_signals``)."""
    rospy.init_node(name, disable_signals=True, **kwargs)
    signal.signal(signal.SIGINT, shutdown_on_signal)
    signal.signal(signal.SIGTERM, shutdown_on_signal)

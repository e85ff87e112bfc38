"""The joint slider window: Debian's joint_state_publisher_gui, run with its PyQt5 crash fixed.

joint_state_publisher_gui 1.15.1 (Debian 12 and 13) passes floats to ``QSlider.setValue``
(``slider.setValue(RANGE/2)`` and the values of ``valueToSlider``); the PyQt5 of both releases
accepts only an int there and the program ends at start-up with ``TypeError: setValue(self,
a0: int): argument 1 has unexpected type 'float'``.  :func:`main` replaces the module's
``QSlider`` by a subclass whose ``setValue`` rounds to the nearest int (a slider step is
1/10000 of the joint range; a non-finite value leaves the slider where it is), then runs the
packaged program itself, so the window, its parameters (``zeros``, ``rate``, ``num_rows``,
``source_list``, ...) and its topic (``joint_states``, one JointState per ``rate`` period,
stamped ``rospy.Time.now()``) are joint_state_publisher_gui's.  With a release that passes
ints already, the subclass changes nothing.
"""
import math
import sys

__all__ = ["int_slider_class", "main"]

PACKAGE = "joint_state_publisher_gui"


def int_slider_class(base):
    """A subclass of the QSlider class `base` whose setValue takes any real number (rounded)."""
    class IntSlider(base):
        def setValue(self, value):          # noqa: N802 - Qt's name
            value = float(value)
            if math.isfinite(value):
                super().setValue(int(round(value)))

    IntSlider.__name__ = IntSlider.__qualname__ = "IntSlider"
    return IntSlider


def main():
    """Run the packaged joint_state_publisher_gui program with QSlider.setValue fixed."""
    import runpy

    import roslib.packages
    try:
        import joint_state_publisher_gui as gui
    except ImportError as exc:
        sys.exit(f"joint_sliders: {exc} (Debian package joint-state-publisher-gui)")
    gui.QSlider = int_slider_class(gui.QSlider)
    found = roslib.packages.find_node(PACKAGE, PACKAGE)
    if not found:
        sys.exit(f"joint_sliders: the {PACKAGE} program was not found "
                 "(Debian package joint-state-publisher-gui)")
    sys.argv[0] = found[0]
    runpy.run_path(found[0], run_name="__main__")

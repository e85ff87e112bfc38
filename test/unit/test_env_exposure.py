"""env.sh keeps ROS 1 (which has no authentication) on the loopback interface by default.

Each case runs ``bash -c 'source env.sh; ...'`` in a clean environment and reads back ROS_IP,
ROS_HOSTNAME and ROS_MASTER_URI:

* nothing preset: ROS_IP = 127.0.0.1 and ROS_MASTER_URI = http://127.0.0.1:11311, so rospy
  nodes and rosmaster bind their XML-RPC and TCPROS sockets to 127.0.0.1 only;
* ROS_IP or ROS_HOSTNAME preset (the deliberate way to open the graph to a network): kept as
  given, and ROS_IP is not added next to a ROS_HOSTNAME;
* ROS_MASTER_URI preset: kept as given.

The last case starts a rospy node's XML-RPC server the way rospy does
(rosgraph.network.get_bind_address) inside the env.sh environment and checks it binds to
127.0.0.1.  env.sh needs a built workspace (``make setup``; CW1_WS selects another one).
Only HOME, PATH and CW1_WS are taken from the caller: the results do not depend on what else
the caller's shell has set.
"""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ENV_SH = REPO / "env.sh"


def _workspace():
    return Path(os.environ.get("CW1_WS", REPO / "build" / "catkin_ws"))


def _require_workspace():
    if not (_workspace() / "devel" / "setup.bash").is_file():
        pytest.skip(f"no built catkin workspace at {_workspace()} (run `make setup`)")


def _source_env(preset, command='printf "%s|%s|%s" "${ROS_IP-<unset>}" '
                                  '"${ROS_HOSTNAME-<unset>}" "${ROS_MASTER_URI-<unset>}"'):
    """Run `source env.sh; command` in a fresh login-like environment: HOME, PATH, the workspace
    choice (CW1_WS) and `preset`; nothing else of the caller's (ROS_IPV6, ROS_NAMESPACE, ...)."""
    env = {k: os.environ[k] for k in ("HOME", "PATH", "CW1_WS") if k in os.environ}
    env.update(preset)
    proc = subprocess.run(["bash", "-c", f'source "{ENV_SH}" && {command}'],
                          capture_output=True, text=True, encoding="utf-8", errors="replace",
                          env=env, cwd="/tmp", timeout=60)
    assert proc.returncode == 0, f"sourcing env.sh failed: {proc.stderr}"
    return proc.stdout


def _vars(preset):
    ros_ip, hostname, master = _source_env(preset).split("|")
    return {"ROS_IP": ros_ip, "ROS_HOSTNAME": hostname, "ROS_MASTER_URI": master}


def test_defaults_are_loopback():
    _require_workspace()
    got = _vars({})
    assert got == {"ROS_IP": "127.0.0.1", "ROS_HOSTNAME": "<unset>",
                   "ROS_MASTER_URI": "http://127.0.0.1:11311"}


def test_preset_ros_ip_is_kept():
    _require_workspace()
    got = _vars({"ROS_IP": "192.0.2.17"})
    assert got["ROS_IP"] == "192.0.2.17"
    assert got["ROS_MASTER_URI"] == "http://127.0.0.1:11311"


def test_preset_ros_hostname_is_kept_and_no_ros_ip_added():
    _require_workspace()
    got = _vars({"ROS_HOSTNAME": "robot.example.org"})
    assert got["ROS_HOSTNAME"] == "robot.example.org"
    assert got["ROS_IP"] == "<unset>"


def test_preset_master_uri_is_kept():
    _require_workspace()
    got = _vars({"ROS_IP": "192.0.2.17", "ROS_MASTER_URI": "http://192.0.2.1:11311"})
    assert got["ROS_MASTER_URI"] == "http://192.0.2.1:11311"
    assert got["ROS_IP"] == "192.0.2.17"


@pytest.mark.parametrize("preset, expected", [
    ({}, "127.0.0.1"),
    ({"ROS_IP": "192.0.2.17"}, "0.0.0.0"),
])
def test_rospy_bind_address(preset, expected):
    """What the variables mean for the sockets: loopback by default, every interface once ROS_IP
    names a network address (rospy binds 0.0.0.0, not just that address)."""
    _require_workspace()
    out = _source_env(preset, "python -c 'import rosgraph.network as n; print(n.get_bind_address())'")
    assert out.strip() == expected

# Source this file (bash) after `make setup`:  source env.sh
# It gives a shell in which roslaunch/rostest/rosrun cw1 ..., rosservice and the
# venv's tools (xacro, pytest) work, and Python is Debian's /usr/bin/python3
# (through the venv, which is made from it) whatever pyenv puts on PATH.
_cw1_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
_cw1_ws="${CW1_WS:-$_cw1_root/build/catkin_ws}"
if [ ! -f "$_cw1_ws/devel/setup.bash" ] || [ ! -x "$_cw1_root/.venv/bin/python" ]; then
  echo "env.sh: run 'make setup' in $_cw1_root first" >&2
  return 1 2>/dev/null || exit 1
fi
# pyenv's shims would shadow the venv's python3: drop them from this shell.
PATH="$(printf '%s' "$PATH" | tr ':' '\n' | grep -v '/\.pyenv/' | paste -sd: -)"
export PATH
unset PYENV_VERSION
# devel/setup.bash runs Debian's profile.d scripts, which set ROS_MASTER_URI to
# localhost: keep the user's value, if any, to apply the default below.
_cw1_master_uri="${ROS_MASTER_URI:-}"
# shellcheck disable=SC1091
source "$_cw1_ws/devel/setup.bash"
# shellcheck disable=SC1091
VIRTUAL_ENV_DISABLE_PROMPT=1 source "$_cw1_root/.venv/bin/activate"
# ROS 1 has no authentication: keep the master and the nodes on loopback unless
# the user chose otherwise (set ROS_IP / ROS_HOSTNAME / ROS_MASTER_URI first).
if [ -z "${ROS_IP:-}" ] && [ -z "${ROS_HOSTNAME:-}" ]; then
  export ROS_IP=127.0.0.1
  unset ROS_IPV6    # rospy would bind ::1, which the loopback master URI below cannot reach
fi
export ROS_MASTER_URI="${_cw1_master_uri:-http://127.0.0.1:11311}"
export CW1_ROOT="$_cw1_root"
unset _cw1_root _cw1_ws _cw1_master_uri

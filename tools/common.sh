# Shared by the tools/ entry points: environment, timed steps, workspace paths.
# shellcheck shell=bash
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
WS="${V2X_WS:-$REPO/build/ws}"
RESULTS="$REPO/build/test-results"

# Debian's ROS Python lives under /usr/bin/python3; a pyenv or venv python3 first on PATH cannot
# import rospy or catkin_pkg, so /usr/bin goes first for everything ROS.
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:$PATH"
export PYTHONDONTWRITEBYTECODE=1
export ROS_PYTHON_VERSION=3
export ROSCONSOLE_STDOUT_LINE_BUFFERED=1

step() {  # step "description" command...: prints progress and duration; fails loudly
  local what="$1"; shift
  local t0=$SECONDS
  echo "==> $what"
  if "$@"; then
    echo "==> $what: done in $((SECONDS - t0)) s"
  else
    local rc=$?
    echo "==> FAILED: $what (exit $rc after $((SECONDS - t0)) s)" >&2
    exit "$rc"
  fi
}

source_ros() {  # the base ROS environment (Ubuntu + Noetic) and, if built, our workspace
  if [ -f /opt/ros/noetic/setup.bash ]; then
    set +u; source /opt/ros/noetic/setup.bash; set -u
  fi
  if [ -f "$WS/devel/setup.bash" ]; then
    set +u; source "$WS/devel/setup.bash"; set -u
  fi
}

# Source me: the environment every arm_selforg process needs on this kind of machine.
# ROS_AUTOMATIC_DISCOVERY_RANGE keeps DDS on loopback (ROS_LOCALHOST_ONLY is ignored by Kilted).
_here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export VENV="${VENV:-$_here/.venv}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export ROS_HOME="${ROS_HOME:-$_here/runs/.ros}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$ROS_HOME/log}"
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export PATH="$VENV/bin:$PATH"
mkdir -p "$ROS_LOG_DIR"
unset _here

#!/usr/bin/env bash
# Set up (if needed) and run every test: unit tests beside each package (src/*/test) and the topic-level
# tests in test/. Extra arguments go to pytest, e.g. scripts/test.sh -k dirt -x
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
VENV=${CLEANBOT_VENV:-$ROOT/.venv}
cd "$ROOT"
# ROS logs of the test processes go to a temporary folder, not ~/.ros.
export ROS_LOG_DIR=${ROS_LOG_DIR:-$(mktemp -d -t cleanbot-ros-log-XXXXXX)}
export PYTHONUNBUFFERED=1
exec "$VENV/bin/python" -m pytest "$@"

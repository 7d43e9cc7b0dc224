#!/usr/bin/env bash
# Set up (if needed) and run every test: unit tests beside each package (src/*/test) and the topic-level
# tests in test/. Extra arguments go to pytest, e.g. scripts/test.sh -k dirt -x
# The tests run in CLEANBOT_TEST_WORKERS processes (pytest-xdist, default 2: the topic-level tests mostly wait on
# processes and simulated time, so two halve the wall time on a 2-core machine); CLEANBOT_TEST_WORKERS=1 runs them
# in one process, where -s shows what they print. A -n given here overrides it.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
VENV=${CLEANBOT_VENV:-$ROOT/.venv}
cd "$ROOT"
# ROS logs of the test processes go to a temporary folder, not ~/.ros.
export ROS_LOG_DIR=${ROS_LOG_DIR:-$(mktemp -d -t cleanbot-ros-log-XXXXXX)}
export PYTHONUNBUFFERED=1
workers=${CLEANBOT_TEST_WORKERS:-2}
if ! [[ $workers =~ ^[1-9][0-9]*$ ]]; then
  echo "scripts/test.sh: CLEANBOT_TEST_WORKERS must be a whole number of at least 1, not '$workers'" >&2
  exit 2
fi
if ((workers > 1)); then
  # worksteal: an idle worker takes queued tests from the other, so the long tests do not pile up at the end.
  set -- -n "$workers" --dist worksteal "$@"
fi
exec "$VENV/bin/python" -m pytest "$@"

#!/usr/bin/env bash
# The main job: set up (if needed), then bring up the main node graph (config/graphs/main.yaml) on an
# embedded scenario, run it to completion, and print what each node did. Results go to results/main/.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
cd "$ROOT"
mkdir -p results/main
# A ROS domain of its own, so the main job neither hears nor disturbs other ROS 2 nodes on this host.
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-42}
export ROS_LOG_DIR=${ROS_LOG_DIR:-$ROOT/results/main/ros_log}
exec "$ROOT/cleanbot" launch "$ROOT/config/graphs/main.yaml" --timeout "${CLEANBOT_MAIN_TIMEOUT:-300}"

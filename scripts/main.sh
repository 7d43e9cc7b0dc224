#!/usr/bin/env bash
# The main job: set up (if needed), then bring up the main node graphs (config/graphs/main.yaml, then
# main_slam.yaml) on embedded data, run them to completion, and print what each node did. Results: results/main/.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
cd "$ROOT"
VENV=${CLEANBOT_VENV:-$ROOT/.venv}
mkdir -p results/main
# A ROS domain of its own, so the main job neither hears nor disturbs other ROS 2 nodes on this host.
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-42}
export ROS_LOG_DIR=${ROS_LOG_DIR:-$ROOT/results/main/ros_log}
# 1. thesis ch. 6 on the simulator: the vacuum robot, localised by the localizer, learns the dirt map of the kitchen
#    over three simulated days, then runs one bounded-dirt cleaning (results/main/cleaning_days.{json,png})
"$ROOT/cleanbot" launch "$ROOT/config/graphs/main_cleaning.yaml" --timeout "${CLEANBOT_MAIN_TIMEOUT:-600}"
# 1b. thesis ch. 7 on what it learned: one high-confidence cleaning (d_max 5 at 99 %, p_clean 0.8, K 500) of the
#     learned kitchen, the learned map its prior and the floor drawn from it, against the systematic sweep of the
#     same area (the simulator core without ROS: benchmarks/cleaning_episodes.py; the
#     replanning_localizer node runs the same loop on the ROS graph). Writes results/main/high_confidence.json.
"$VENV/bin/python" "$ROOT/benchmarks/high_confidence_cleaning.py" --learned results/main/cleaning_days.npz \
  --area 4.3 0.3 7.9 2.95 --p-clean 0.8 --particles 500 --out results/main
# 2. SLAM on the sample bag, scored against its ground truth; map_builder writes its maps while stopping (the
#    graph file gives it stop_timeout_s: 300)
"$ROOT/cleanbot" launch "$ROOT/config/graphs/main_slam.yaml" --timeout "${CLEANBOT_MAIN_TIMEOUT:-300}"
# 3. coverage of the chair by the PR2 arm: Euclidean TSP against Curvature-GTSP (thesis Tables 4.1/4.2), on the
#    cloud the simulated head camera sees of it
"$ROOT/cleanbot" run cleanbot_sim scan_object --scenario objects --object chair --output results/main/chair_cloud.npy
"$ROOT/cleanbot" run cleanbot_coverage compare_coverage_methods --object chair --cloud results/main/chair_cloud.npy \
  --methods euclidean_tsp curvature_gtsp --output results/main/coverage_chair.json
"$ROOT/cleanbot" launch "$ROOT/config/graphs/table_cleaning.yaml" --timeout "${CLEANBOT_MAIN_TIMEOUT:-300}"
echo "main job done; results in $ROOT/results/main/ and $ROOT/results/table_cleaning/"

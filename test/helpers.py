"""Small helpers shared by the topic-level tests."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from cleanbot_tools.testing import wait_for_action_server

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
CLEANBOT = Path(sys.prefix) / "bin" / "cleanbot"
PACKAGES = ["cleanbot_msgs", "cleanbot_tools", "cleanbot_sim", "cleanbot_slam", "cleanbot_coverage", "cleanbot_dirt"]


def run_cleanbot(
    *args: str, env: dict | None = None, timeout: float = 60.0, cwd: Path = ROOT
) -> subprocess.CompletedProcess:
    return subprocess.run([str(CLEANBOT), *args], capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          env={**os.environ, **(env or {})})


def next_log_line(graph, process, seen: int, text: str, timeout_s: float, where: str) -> tuple[str, int]:
    """The first line of a node process's output holding `text` after character `seen` (waiting for it, failing if
    the node dies), and the position after that line: the cursor for the next call."""
    graph.wait_for(lambda: text in process.output()[seen:], timeout_s, f"'{text}' in {where}")
    output = process.output()
    start = output.index(text, seen)
    line_start = output.rfind("\n", 0, start) + 1
    line_end = output.find("\n", start)
    end = line_end if line_end >= 0 else len(output)
    return output[line_start:end], end


CAMERA_TOPICS = ("/camera/rgb/image_color", "/camera/depth/image", "/camera/rgb/camera_info")


def camera_publishers(graph, node, process, timeout_s: float):
    """Reliable publishers of colour, depth and camera_info on `node`, returned once the node under test (`process`,
    a map builder or frontend) has subscribed to all three and logged that it is connected to each: its best-effort
    subscriptions drop what comes before they have matched our publishers themselves."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo, Image

    qos = QoSProfile(depth=30, reliability=ReliabilityPolicy.RELIABLE)
    publishers = tuple(node.create_publisher(msg_type, topic, qos)
                       for msg_type, topic in zip((Image, Image, CameraInfo), CAMERA_TOPICS))
    graph.wait_for(lambda: all(p.get_subscription_count() for p in publishers), timeout_s,
                   f"{process.name} to subscribe to colour, depth and camera_info")
    for topic in CAMERA_TOPICS:
        line = f"connected to a publisher on {topic}"
        graph.wait_for(lambda line=line: line in process.output(), timeout_s,
                       f"{process.name} to connect to our publisher on {topic}")
    return publishers


def start_coverage_planner(graph, **params):
    """The coverage_planner node with config/coverage_planner.yaml and these parameters."""
    return graph.start_node("cleanbot_coverage", "coverage_planner", params_file=CONFIG / "coverage_planner.yaml",
                            params=params)


def send_coverage_goal(graph, client, goal, feedback: list | None = None):
    """Send a PlanCoverage goal once the action server is there; the goal handle (accepted or not)."""
    wait_for_action_server(graph.wait_for, client, 60, "the plan_coverage action server")
    sent = client.send_goal_async(goal, feedback_callback=(feedback.append if feedback is not None else None))
    graph.wait_for(sent.done, 10, "the plan_coverage goal to be answered")
    return sent.result()


def plan_coverage_goal(graph, client, goal, timeout_s: float, feedback: list | None = None):
    """Send a PlanCoverage goal, which must be accepted, and wait for its result."""
    handle = send_coverage_goal(graph, client, goal, feedback)
    assert handle.accepted
    result = handle.get_result_async()
    graph.wait_for(result.done, timeout_s, "the plan_coverage result")
    return result.result().result


APARTMENT_START = (1.0, 1.0, 0.0)   # the apartment's start pose


def start_sim_and_localizer(graph, seed: int = 4, **sim_params):
    """The simulator in the apartment with odometry noise (alpha 0.02), and the localizer told the start pose
    closely (variances 0.01); returns the localizer's process once it has the map."""
    graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml",
                     params={"scenario": "apartment", "seed": seed, "real_time_factor": 2.0, "odom_alpha1": 0.02,
                             "odom_alpha2": 0.02, "odom_alpha3": 0.02, "odom_alpha4": 0.02, **sim_params})
    localizer = graph.start_node("cleanbot_dirt", "localizer", params_file=CONFIG / "localizer.yaml",
                                 params={"use_sim_time": True, "initial_pose_x": APARTMENT_START[0],
                                         "initial_pose_y": APARTMENT_START[1], "initial_cov_xx": 0.01,
                                         "initial_cov_yy": 0.01, "initial_cov_aa": 0.01})
    localizer.wait_for_output("map of", 30)
    return localizer

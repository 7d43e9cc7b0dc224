"""The cleanbot command as a user meets it: clear one-line errors, `run` and `launch` with real nodes, introspection."""
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from rosgraph_msgs.msg import Clock

from cleanbot_tools.testing import wait_for
from helpers import CLEANBOT, CONFIG, run_cleanbot


def _one_line_error(result: subprocess.CompletedProcess) -> str:
    assert result.returncode != 0
    assert "Traceback" not in result.stderr + result.stdout
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    return lines[0]


def test_unknown_package_is_a_one_line_error():
    line = _one_line_error(run_cleanbot("run", "cleanbot_nope", "sim"))
    assert "package 'cleanbot_nope' not found" in line


def test_unknown_executable_lists_the_packages_executables():
    line = _one_line_error(run_cleanbot("run", "cleanbot_sim", "simulator"))
    assert "has no executable 'simulator'" in line and "sim" in line and "record_tum_bag" in line


def test_malformed_parameters_file_is_a_one_line_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    rate_hz: [50\n")
    line = _one_line_error(run_cleanbot("run", "cleanbot_sim", "sim", "--ros-args", "--params-file", str(bad)))
    assert "bad.yaml" in line and "invalid YAML" in line


def test_a_node_given_a_bad_parameter_value_exits_with_a_one_line_error(ros_domain_id, tmp_path):
    result = run_cleanbot("run", "cleanbot_slam", "graph_backend", "--ros-args", "-p", "robust_kernel:=cauchy",
                          env={"ROS_DOMAIN_ID": str(ros_domain_id), "ROS_LOG_DIR": str(tmp_path)})
    line = _one_line_error(result)
    assert "robust_kernel" in line and "cauchy" in line


def test_a_camera_node_given_an_unknown_sensor_reliability_exits_with_a_one_line_error(ros_domain_id, tmp_path):
    result = run_cleanbot("run", "cleanbot_slam", "map_builder", "--ros-args", "-p", "sensor_reliability:=sometimes",
                          env={"ROS_DOMAIN_ID": str(ros_domain_id), "ROS_LOG_DIR": str(tmp_path)})
    line = _one_line_error(result)
    assert "sensor_reliability" in line and "sometimes" in line and "best_effort, reliable" in line


@pytest.mark.parametrize("executable, parameter, value, expected", [
    ("cleaning_planner", "bounded_time_search", "greedy", "incremental, bisection"),
    ("cleaning_planner", "lane_overlap_m", "0.5", "must be less than cleaning_width_m"),
    ("cleaning_days", "policy", "mop", "bounded_dirt or bounded_time"),
    ("cleaning_days", "coverage_regions", "[1.0, 2.0, 3.0]", "groups of four"),
    ("path_follower", "pose_type", "odometry", "pose_stamped, pose_with_covariance"),
])
def test_the_ch6_nodes_given_a_bad_parameter_value_exit_with_a_one_line_error(ros_domain_id, tmp_path, executable,
                                                                               parameter, value, expected):
    result = run_cleanbot("run", "cleanbot_dirt", executable, "--ros-args", "-p", f"{parameter}:={value}",
                          env={"ROS_DOMAIN_ID": str(ros_domain_id), "ROS_LOG_DIR": str(tmp_path)})
    line = _one_line_error(result)
    assert parameter in line and expected in line, line


def test_unknown_scenario_is_a_one_line_error(ros_domain_id, tmp_path):
    result = run_cleanbot("run", "cleanbot_sim", "sim", "--ros-args", "-p", "scenario:=moonbase",
                          env={"ROS_DOMAIN_ID": str(ros_domain_id), "ROS_LOG_DIR": str(tmp_path)})
    assert "unknown scenario 'moonbase' (available: apartment" in _one_line_error(result)


def test_graph_naming_a_missing_node_is_a_one_line_error(tmp_path):
    graph = tmp_path / "g.yaml"
    graph.write_text("nodes:\n  - {name: ghost, package: cleanbot_sim, executable: teleport}\n")
    line = _one_line_error(run_cleanbot("launch", str(graph)))
    assert "node 'ghost'" in line and "no executable 'teleport'" in line


def test_graph_with_a_malformed_parameters_file_is_a_one_line_error(tmp_path):
    (tmp_path / "p.yaml").write_text("just a string\n")
    graph = tmp_path / "g.yaml"
    graph.write_text("nodes:\n  - {package: cleanbot_sim, executable: sim, parameters: [p.yaml]}\n")
    line = _one_line_error(run_cleanbot("launch", str(graph)))
    assert "p.yaml" in line and "expected a mapping" in line


def test_run_starts_a_node_with_a_params_file_from_config(ros_graph):
    process = ros_graph.start_command("sim", [str(CLEANBOT), "run", "cleanbot_sim", "sim", "--ros-args",
                                              "--params-file", str(CONFIG / "sim.yaml")])
    clocks = []
    ros_graph.context.node("clock_probe").create_subscription(Clock, "/clock", clocks.append, 10)
    ros_graph.wait_for(lambda: len(clocks) > 10, 30, "/clock from the sim started by `cleanbot run`")
    assert clocks[-1].clock.sec * 1e9 + clocks[-1].clock.nanosec > clocks[0].clock.sec * 1e9 + clocks[0].clock.nanosec
    assert process.stop() == 0  # SIGINT: the node shuts down cleanly
    assert "simulated" in process.output() and "Traceback" not in process.output()


def _launch(graph: Path, ros_graph, *extra: str):
    return ros_graph.start_command("launch", [str(CLEANBOT), "launch", str(graph), *extra],
                                   env={"CLEANBOT_CONFIG": str(CONFIG)})


def _child_pids(output: str) -> list[int]:
    return [int(pid) for pid in re.findall(r"started '[^']+' \([^)]*pid (\d+)\)", output)]


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    status = Path(f"/proc/{pid}/status")
    return not status.exists() or "zombie" in status.read_text().lower()


def test_launch_stops_all_nodes_when_a_required_node_dies(ros_graph, tmp_path):
    graph = tmp_path / "dying.yaml"
    graph.write_text(f"""
description: a sim and a tour solver; the solver is killed
nodes:
  - name: sim
    package: cleanbot_sim
    executable: sim
    parameters: [{CONFIG / 'sim.yaml'}]
  - name: solver
    package: cleanbot_coverage
    executable: tour_solver
""")
    launcher = _launch(graph, ros_graph)
    wait_for(lambda: len(_child_pids(launcher.output())) == 2, 30, "both nodes started", launcher.output)
    sim_pid, solver_pid = _child_pids(launcher.output())
    launcher.wait_for_output("[sim] ", 30)
    os.kill(solver_pid, signal.SIGKILL)
    wait_for(lambda: not launcher.is_running(), 30, "the launcher to stop the graph", launcher.output)
    assert launcher.process.returncode == 1
    assert "required node 'solver' exited with status -9 (killed by SIGKILL)" in launcher.output()
    assert _gone(sim_pid) and _gone(solver_pid)
    assert "[sim] " in launcher.output() and "simulated" in launcher.output()  # the sim shut down cleanly


def test_ctrl_c_on_launch_stops_every_node(ros_graph, tmp_path):
    graph = tmp_path / "two.yaml"
    graph.write_text(f"""
nodes:
  - {{name: sim, package: cleanbot_sim, executable: sim, parameters: [{CONFIG / 'sim.yaml'}]}}
  - {{name: backend, package: cleanbot_slam, executable: graph_backend}}
""")
    launcher = _launch(graph, ros_graph)
    wait_for(lambda: len(_child_pids(launcher.output())) == 2, 30, "both nodes started", launcher.output)
    launcher.wait_for_output("[sim] ", 30)
    os.kill(launcher.process.pid, signal.SIGINT)
    wait_for(lambda: not launcher.is_running(), 30, "the launcher to exit", launcher.output)
    assert launcher.process.returncode == 130
    assert all(_gone(pid) for pid in _child_pids(launcher.output()))


def test_topics_echo_and_hz_see_the_simulator(ros_graph, config_dir, tmp_path):
    ros_graph.start_node("cleanbot_sim", "sim", params_file=config_dir / "sim.yaml")
    env = {"ROS_DOMAIN_ID": str(ros_graph.domain_id), "ROS_LOG_DIR": str(tmp_path)}
    deadline = time.monotonic() + 30
    while True:
        topics = run_cleanbot("topics", "-t", "--wait", "2", env=env)
        if "/dirt_sensor [cleanbot_msgs/msg/DirtSensorReading]" in topics.stdout or time.monotonic() > deadline:
            break
    assert topics.returncode == 0
    for expected in (
        "/clock [rosgraph_msgs/msg/Clock]",
        "/tf [tf2_msgs/msg/TFMessage]",
        "/odom [nav_msgs/msg/Odometry]",
    ):
        assert expected in topics.stdout

    echo = run_cleanbot("echo", "/ground_truth/pose", "--count", "1", "--timeout", "20", env=env)
    assert echo.returncode == 0, echo.stderr
    assert "frame_id: 'map'" in echo.stdout and "position:" in echo.stdout

    hz = run_cleanbot("hz", "/clock", "--duration", "3.5", "--timeout", "20", env=env)
    assert hz.returncode == 0, hz.stderr
    rates = [float(r) for r in re.findall(r"average rate: ([0-9.]+) Hz", hz.stdout)]
    assert rates and 25.0 < rates[-1] < 75.0   # 50 Hz at real-time factor 1, on a loaded 2-core machine

    silent = run_cleanbot("echo", "/no_such_topic", "--timeout", "1", env=env)
    assert "not seen within 1 s" in _one_line_error(silent)

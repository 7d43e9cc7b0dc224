"""The table_cleaner node with the simulator (thesis ch. 5), over topics and actions: on the `table` scenario it
learns within 4 cells, stops by itself and leaves no more paint (the simulator's ground truth, which the cleaner
never reads) than sweeping every cell, in fewer steps; it saves what it learned and reuses it; more classes than
colours, a camera without depth and a table out of reach end the goal with the reason and leave the node serving."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import yaml
from action_msgs.msg import GoalStatus
from action_msgs.srv import CancelGoal
from nav_msgs.msg import OccupancyGrid

from cleanbot_msgs.action import CleanTable
from cleanbot_tools.actions import RaceFreeActionClient
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.testing import wait_for, wait_for_action_server
from helpers import CLEANBOT, CONFIG

# The head camera at the sim's default 640 x 480, as benchmarks/table_cleaning.py's. A frame takes about 0.1 s to
# render: 2 Hz at twice real time keep the simulator within a fifth of a core, beside the other tests' processes.
SIM = {"scenario": "table", "real_time_factor": 2.0, "camera_rate_hz": 2.0}


def _clean(graph, client, timeout_s=300.0, **goal) -> CleanTable.Result:
    wait_for_action_server(graph.wait_for, client, 60, "the clean_table action server")
    sent = client.send_goal_async(CleanTable.Goal(**goal))
    graph.wait_for(sent.done, 20, "the clean_table goal to be answered")
    assert sent.result().accepted
    result = sent.result().get_result_async()
    graph.wait_for(result.done, timeout_s, "the clean_table result")
    return result.result().result


def _certain_table(tmp_path: Path) -> dict:
    """The `table` scenario with paint that always comes off, so that the comparison with sweeping is exact
    (p_remove_paint 0.93 leaves a 1 cm speck now and then, under the stop rule's share of a cell: benchmarks)."""
    scenario = yaml.safe_load((CONFIG / "scenarios" / "table.yaml").read_text())
    scenario["table"]["p_remove_paint"] = 1.0
    (tmp_path / "certain_table.yaml").write_text(yaml.safe_dump(scenario))
    return {**SIM, "scenario": "certain_table", "scenario_dir": str(tmp_path)}


def _paint_seen(graph, name: str) -> list:
    """The simulator's true paint cells (ground truth, for evaluation only), each time it changes."""
    paint = []
    graph.context.node(name).create_subscription(
        OccupancyGrid, "/ground_truth/table_paint", lambda m: paint.append(int((np.array(m.data) == 100).sum())),
        LATCHED)
    graph.wait_for(lambda: paint, 60, "the simulator's ground truth of the table")
    return paint


def test_the_cleaner_learns_stops_by_itself_and_leaves_no_more_paint_than_sweeping(ros_graph, tmp_path):
    sim_params = _certain_table(tmp_path)
    sim = ros_graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml", params=sim_params)
    cleaner = ros_graph.start_node("cleanbot_dirt", "table_cleaner", params_file=CONFIG / "table_cleaner.yaml",
                                   params={"transitions_dir": str(tmp_path / "learned")})
    # The same table without depth: its depth topic is one nobody publishes.
    blind_cleaner = ros_graph.start_node(
        "cleanbot_dirt", "table_cleaner", "-r", "__ns:=/blind", "-r", "camera/rgb/image_color:=/camera/rgb/image_color",
        "-r", "camera/rgb/camera_info:=/camera/rgb/camera_info",
        "-r", "arm_controller/execute_trajectory:=/arm_controller/execute_trajectory", name="blind_cleaner",
        params_file=CONFIG / "table_cleaner.yaml", params={"view_timeout_s": 3.0, "transitions_dir": str(tmp_path)})
    node = ros_graph.context.node("table_probe")
    client = RaceFreeActionClient(node, CleanTable, "/clean_table")
    blind = RaceFreeActionClient(node, CleanTable, "/blind/clean_table")
    paint = _paint_seen(ros_graph, "paint_probe")
    paint_before = paint[-1]

    too_many = _clean(ros_graph, client, classes=6)
    assert not too_many.success and "colour" in too_many.message, too_many.message
    no_depth = _clean(ros_graph, blind, classes=2)
    assert not no_depth.success and "no depth image on camera/depth/image" in no_depth.message, no_depth.message

    learned = _clean(ros_graph, client, classes=2, alpha=-1.0)
    assert learned.success, learned.message
    assert learned.cells == learned.reachable_cells == 132, learned.message
    assert learned.converged and 1 <= len(learned.learning_cells) <= 4, learned.learning_cells
    assert learned.stop_reason.startswith("the table as seen needs no more wiping"), learned.stop_reason
    assert np.isclose(np.reshape(learned.transition, (2, 2)).sum(axis=1), 1.0).all()
    ros_graph.wait_for(lambda: paint[-1] < paint_before, 30, "the ground truth after the cleaning")
    learned_left = paint[-1]

    saved = Path(learned.transitions_file)
    assert saved.exists() and saved.with_suffix(".png").exists()
    again = _clean(ros_graph, client, classes=2, alpha=-1.0, reuse_learned=True)
    assert again.success and len(again.learning_cells) == 0 and again.converged, again.message
    assert again.cleaning_steps < learned.reachable_cells, again.message
    still_blind = _clean(ros_graph, blind, classes=2)    # the failed node still serves
    assert not still_blind.success and "no depth image" in still_blind.message

    # The sweeping baseline through the node, on the same table anew (a fresh simulator and cleaner).
    for process in (blind_cleaner, cleaner, sim):
        process.stop()
    ros_graph.start_node("cleanbot_sim", "sim", name="sim_again", params_file=CONFIG / "sim.yaml",
                         params=sim_params)
    ros_graph.start_node("cleanbot_dirt", "table_cleaner", name="sweeping_cleaner",
                         params_file=CONFIG / "table_cleaner.yaml", params={"transitions_dir": str(tmp_path)})
    paint_again = _paint_seen(ros_graph, "paint_probe_again")
    assert paint_again[-1] == paint_before
    swept = _clean(ros_graph, RaceFreeActionClient(node, CleanTable, "/clean_table"), classes=2,
                   policy="sweeping")
    assert swept.success and swept.cleaning_steps == swept.reachable_cells == 132, swept.message
    ros_graph.wait_for(lambda: paint_again[-1] < paint_before, 30, "the ground truth after sweeping")
    assert learned_left <= paint_again[-1], (learned_left, paint_again)
    assert learned.cleaning_steps < swept.cleaning_steps / 2, (learned.cleaning_steps, swept.cleaning_steps)


def _sim_and_cleaner_on(ros_graph, tmp_path, name: str, scenario_yaml: str) -> RaceFreeActionClient:
    """The sim on scenario `name` (written to tmp_path) and a table_cleaner; a client of its clean_table."""
    (tmp_path / f"{name}.yaml").write_text(scenario_yaml)
    ros_graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml",
                         params={**SIM, "scenario": name, "scenario_dir": str(tmp_path)})
    ros_graph.start_node("cleanbot_dirt", "table_cleaner", params_file=CONFIG / "table_cleaner.yaml",
                         params={"transitions_dir": str(tmp_path / "learned")})
    return RaceFreeActionClient(ros_graph.context.node("table_probe"), CleanTable, "/clean_table")


def test_a_table_out_of_reach_is_refused_with_the_reason(ros_graph, tmp_path):
    client = _sim_and_cleaner_on(ros_graph, tmp_path, "far_table", "base: table\ntable:\n  center: [1.0, -0.3]\n"
                                 "  size: [0.45, 0.49]\n  height_m: 0.6\n  cell_size_m: 0.02\n")
    far = _clean(ros_graph, client, classes=2)
    assert not far.success and "out of the arm's reach" in far.message, far.message
    sweep = _clean(ros_graph, client, classes=2, policy="sweeping")
    assert not sweep.success and "out of the arm's reach" in sweep.message, sweep.message


def test_no_table_in_view_is_refused_with_the_reason(ros_graph, tmp_path):
    client = _sim_and_cleaner_on(ros_graph, tmp_path, "head_up", "base: table\nrobot: {type: pr2, base: [0.0, 0.0, "
                                 "0.0], torso_m: 0.1, head_pan_tilt: [0.0, -0.4], arm_start: [-2.0, 0.0, -1.5, -1.8, "
                                 "0.0, -1.0, 0.0]}\n")
    for _ in range(2):      # and the node still serves
        blind = _clean(ros_graph, client, classes=2)
        assert not blind.success and "no table in view" in blind.message, blind.message


def test_an_arm_motion_cancelled_mid_way_is_recovered_from(ros_graph, tmp_path):
    ros_graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml", params=SIM)
    ros_graph.start_node("cleanbot_dirt", "table_cleaner", params_file=CONFIG / "table_cleaner.yaml",
                         params={"transitions_dir": str(tmp_path / "learned")})
    node = ros_graph.context.node("table_probe")
    client = RaceFreeActionClient(node, CleanTable, "/clean_table")
    stages = []
    wait_for_action_server(ros_graph.wait_for, client, 60, "the clean_table action server")
    # A user's cancel of the cleaning itself ends the run (the arm's trajectory with it).
    sent = client.send_goal_async(CleanTable.Goal(classes=2), feedback_callback=lambda f: stages.append(
        f.feedback.stage))
    ros_graph.wait_for(lambda: "learn" in stages, 120, "the cleaner's first learning action")
    ros_graph.wait_for(sent.done, 20, "the clean_table goal to be answered")
    cancel = sent.result().cancel_goal_async()
    ros_graph.wait_for(cancel.done, 20, "the cancel to be answered")
    result = sent.result().get_result_async()
    ros_graph.wait_for(result.done, 60, "the cancelled goal's result")
    assert result.result().status == GoalStatus.STATUS_CANCELED, result.result()
    assert result.result().result.message.startswith("cancelled ("), result.result().result
    stages.clear()
    sent = client.send_goal_async(CleanTable.Goal(classes=2, alpha=-1.0), feedback_callback=lambda f: stages.append(
        f.feedback.stage))
    ros_graph.wait_for(lambda: "act" in stages, 120, "the cleaner's first cleaning round")
    # A fault of the arm controller: every goal of the arm action cancelled (an empty CancelGoal request, the
    # action protocol's "cancel all"), while the round's trajectory runs.
    # The round's trajectory is sent once its IK is done: ask until a running goal was cancelled.
    deadline = time.monotonic() + 60.0
    while True:
        cancelled = ros_graph.context.call(node, CancelGoal, "/arm_controller/execute_trajectory/_action/cancel_goal",
                                           CancelGoal.Request())
        if cancelled.goals_canceling or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    assert len(cancelled.goals_canceling) == 1, cancelled
    ros_graph.wait_for(sent.done, 20, "the clean_table goal to be answered")
    result = sent.result().get_result_async()
    ros_graph.wait_for(result.done, 300, "the clean_table result")
    report = result.result().result
    assert report.success and len(report.arm_failures) == 1, report.message
    assert "the arm did not finish the trajectory" in report.arm_failures[0], report.arm_failures
    assert report.stop_reason.startswith("the table as seen needs no more wiping"), report.stop_reason


def test_the_table_cleaning_graph_cleans_the_table_and_writes_the_result(ros_graph, tmp_path):
    """`./cleanbot launch table_cleaning`, as the README gives it, with the results moved to tmp_path."""
    graph = tmp_path / "table_cleaning.yaml"
    text = (CONFIG / "graphs" / "table_cleaning.yaml").read_text()
    for old in ("../", "results/table_cleaning"):
        assert old in text, f"config/graphs/table_cleaning.yaml has no '{old}' any more: update this test"
    graph.write_text(text.replace("../", f"{CONFIG}/").replace("results/table_cleaning", str(tmp_path / "out")))
    launcher = ros_graph.start_command("launch", [str(CLEANBOT), "launch", str(graph), "--timeout", "240"])
    wait_for(lambda: not launcher.is_running(), 280, "the table cleaning graph to finish", launcher.output)
    assert launcher.process.returncode == 0, launcher.output()
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    assert result["success"] and result["converged"] and result["cells"] == 132, result
    assert result["stop_reason"].startswith("the table as seen needs no more wiping"), result
    assert (tmp_path / "out" / "wiping_transitions_k2.png").stat().st_size > 5_000
    assert "learned P-hat (rows before, columns after)" in launcher.output()

"""The replanning localizer on the simulator (issue 15): the thesis's Table 7.1 set-up with fewer cells. The apartment
with a clean floor; five cells made dirty (Poisson draws of lambda_0 in 10..25, put there by ~/spread_dirt); the
prior is that lambda_0. sim -> replanning_localizer -> path_follower on its estimate: the run ends by itself with
the policy empty, and every dirty cell's ground-truth dirt is at most d_max. Then its bad input, a kidnapping and a
stop with Ctrl-C."""
from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Path
from std_msgs.msg import String

from cleanbot_models.grid import GridGeometry
from cleanbot_msgs.msg import DirtMap, DirtSensorReading
from cleanbot_msgs.srv import GetDirtMap
from cleanbot_tools.grid_messages import dirt_grid_msg
from cleanbot_tools.qos import LATCHED
from cleanbot_tools.stamps import s_to_stamp
from helpers import CONFIG

D_MAX = 5.0
GRID = GridGeometry(0.10, 80, 60)           # the apartment's dirt grid (8 m x 6 m at 0.1 m)
SPOTS = {(15, 20): 10.0, (22, 25): 15.0, (13, 30): 20.0, (20, 35): 25.0, (28, 22): 15.0}   # (row, col): lambda_0
START = (1.0, 1.0)


def _prior_msg(spots: dict, grid: GridGeometry = GRID) -> DirtMap:
    expected = np.zeros(grid.shape)
    for (row, col), amount in spots.items():
        expected[row, col] = amount
    return dirt_grid_msg(grid, np.zeros(grid.shape), expected, np.full(grid.shape, np.nan), 0.0, 0.0, "map")


def _start(ros_graph, tmp_path, **params):
    """(sim, replanning_localizer)."""
    sim = ros_graph.start_node("cleanbot_sim", "sim", params_file=CONFIG / "sim.yaml",
                         # real time: the joint filter's work per simulated second fits a loaded CI machine
                         params={"scenario": "apartment_spots", "seed": 3, "real_time_factor": 1.0,
                                 "odom_alpha1": 0.02, "odom_alpha2": 0.02, "odom_alpha3": 0.02, "odom_alpha4": 0.02})
    return sim, ros_graph.start_node(
        "cleanbot_dirt", "replanning_localizer", params_file=CONFIG / "replanning_localizer.yaml",
        params={"use_sim_time": True, "initial_pose_x": START[0], "initial_pose_y": START[1],
                "initial_cov_xx": 0.01, "initial_cov_yy": 0.01, "initial_cov_aa": 0.01, "alpha1": 0.02,
                "alpha2": 0.02, "alpha3": 0.02, "alpha4": 0.02, "belief_file": str(tmp_path / "belief.npz"),
                **params})


def _spot_texts(spots: dict) -> str:
    """dirt_spots' 'x,y,lambda_0 ...' of (row, col): lambda_0 on GRID."""
    return " ".join(f"{GRID.origin_x_m + (col + 0.5) * GRID.resolution_m:.2f},"
                    f"{GRID.origin_y_m + (row + 0.5) * GRID.resolution_m:.2f},{rate:g}"
                    for (row, col), rate in spots.items())


def _truth(ctx, node) -> np.ndarray:
    grid = ctx.call(node, GetDirtMap, "/ground_truth/dirt", GetDirtMap.Request(), timeout_s=30.0).map
    return np.array(grid.expected_dirt).reshape(grid.info.height, grid.info.width)


@pytest.mark.timeout(600)
def test_the_run_ends_by_itself_with_every_dirty_cell_below_d_max(ros_graph, tmp_path):
    ctx = ros_graph.context
    node = ctx.node("replanning_probe")
    plans, statuses = [], []
    node.create_subscription(Path, "/plan", plans.append, LATCHED)
    node.create_subscription(String, "/replanning_localizer/status", lambda m: statuses.append(m.data), LATCHED)
    _, replanner = _start(ros_graph, tmp_path, exit_when_finished=True)
    replanner.wait_for_output("map of", 60)
    # The user's way (README): dirt_spots puts the Poisson draws down and publishes the prior.
    spots = ros_graph.start_node("cleanbot_sim", "dirt_spots", params_file=CONFIG / "dirt_spots.yaml",
                                 params={"use_sim_time": True, "spots": _spot_texts(SPOTS), "seed": 5})
    spots.wait_for_output("published the prior on /dirt_map", 60)
    replanner.wait_for_output("run started on the prior", 30)
    before = _truth(ctx, node)
    amounts = {cell: int(before[cell]) for cell in SPOTS}
    assert all(f"cell ({r}, {c}) lambda_0 {SPOTS[(r, c)]:g}: {a} specks" in spots.output()
               for (r, c), a in amounts.items()), spots.output()
    assert sum(amounts.values()) == before.sum() > 0        # the floor was clean before
    follower = ros_graph.start_node(
        "cleanbot_dirt", "path_follower", "-r", "path:=/plan", params_file=CONFIG / "path_follower.yaml",
        params={"use_sim_time": True, "pose_type": "pose_with_covariance", "dead_reckoning": True,
                "exit_at_end": False, "timeout_s": 1200.0})
    ros_graph.wait_for(lambda: not replanner.is_running(), 480, "the replanning localizer to finish its run")
    output = replanner.output()
    assert replanner.stop() == 0, output      # it ended by itself: stopped, not dead, for the waits below
    assert "run started on the prior" in output and "finished:" in output, output
    after = _truth(ctx, node)
    left = {cell: after[cell] for cell in SPOTS}
    print(f"true dirt before {amounts}, after {left}; {statuses[-1]}")
    assert max(left.values()) <= D_MAX, (left, output)
    ros_graph.wait_for(lambda: statuses and statuses[-1].startswith("finished:"), 10, "the finished status")
    assert "path changes" in statuses[-1]
    ros_graph.wait_for(lambda: plans and not plans[-1].poses, 10, "the run's end: an empty path, the follower stops")
    assert follower.is_running()                  # it waits for the next path
    with np.load(tmp_path / "belief.npz") as saved:
        belief, held = saved["expected_dirt"], saved["held_cells"]
    # the robot may end standing on cells (held by the particles): they too are judged by their belief
    assert belief.shape == GRID.shape and all(belief.flat[c] < D_MAX for c in held), (held, belief.flat[held])
    # the belief agrees: every spot's expected dirt is well below d_max (its 99 % quantile is at most d_max)
    assert all(belief[cell] < D_MAX for cell in SPOTS), {cell: belief[cell] for cell in SPOTS}
    assert "/ground_truth" not in output


@pytest.mark.timeout(300)
def test_bad_input_a_kidnapping_and_ctrl_c(ros_graph, tmp_path):
    ctx = ros_graph.context
    node = ctx.node("replanning_probe")
    statuses = []
    node.create_subscription(String, "/replanning_localizer/status", lambda m: statuses.append(m.data), LATCHED)
    prior = node.create_publisher(DirtMap, "/dirt_map", LATCHED)
    readings = node.create_publisher(DirtSensorReading, "/dirt_sensor", 10)
    initial = node.create_publisher(PoseWithCovarianceStamped, "/initialpose", 10)
    # An update on every scan of the standing robot: the kidnapping shows without driving.
    _, replanner = _start(ros_graph, tmp_path, max_dirt_count=1000, update_min_d=0.0, update_min_a=0.0)
    replanner.wait_for_output("map of", 60)
    ros_graph.wait_for(lambda: readings.get_subscription_count() and prior.get_subscription_count(), 20,
                       "the subscriptions")

    # Readings before the run started (no prior yet): counted, nothing learned from them.
    replanner.wait_for_output("ignored dirt readings before the run started", 30)
    for interval, count, reason in ((math.nan, 3, "ignored a dirt reading with interval_s nan"),
                                    (-0.1, 3, "ignored a dirt reading with interval_s -0.1"),
                                    (0.1, 5000, "ignored a dirt reading of 5000 specks: more than max_dirt_count")):
        reading = DirtSensorReading(count=count, interval_s=interval)
        reading.header.stamp = s_to_stamp(1.0)
        readings.publish(reading)
        replanner.wait_for_output(reason, 10)
        assert replanner.is_running()
    # A dirt map of another grid than the map's floor (4 m x 3 m of an 8 m x 6 m apartment).
    prior.publish(_prior_msg({(5, 5): 20.0}, GridGeometry(0.10, 40, 30)))
    replanner.wait_for_output("ignored a dirt map: its grid (0.00, 0.00)-(4.00, 3.00) m is not the map's", 10)
    ros_graph.wait_for(lambda: statuses and statuses[-1].startswith("waiting: the dirt map"), 20,
                       "the status to say it waits for the dirt map")

    # The right prior: the run starts (no follower here: the robot stands at its start).
    prior.publish(_prior_msg({(20, 35): 20.0, (28, 22): 15.0}))
    replanner.wait_for_output("run started on the prior", 30)
    ros_graph.wait_for(lambda: statuses[-1].startswith("running:"), 20, "a running status")

    # Kidnapped: told it stands in the sofa (1.0, 5.6), it finds the scans fit badly, and the replan from there
    # finds no route (the position is no place to drive from): the old route stays, the node runs on.
    told = PoseWithCovarianceStamped()
    told.header.frame_id = "map"
    told.pose.pose.position.x, told.pose.pose.position.y, told.pose.pose.orientation.w = 1.0, 5.6, 1.0
    covariance = np.zeros((6, 6))
    covariance[0, 0] = covariance[1, 1] = covariance[5, 5] = 1e-4
    told.pose.covariance = covariance.ravel().tolist()
    initial.publish(told)
    replanner.wait_for_output("re-initialised at (1.00, 5.60, 0.00)", 10)
    replanner.wait_for_output("the particles fit the scan badly", 20)
    replanner.wait_for_output("kept the old route: the robot's position is not a place it can drive from", 20)
    assert replanner.is_running()
    count = len(statuses)
    ros_graph.wait_for(lambda: len(statuses) > count, 20, "a status after the kidnapping")

    # Ctrl-C mid-run: the belief is saved whole.
    assert replanner.stop(timeout_s=20.0) == 0, replanner.output()
    assert "stopped before the end: belief saved to" in replanner.output()
    with np.load(tmp_path / "belief.npz") as saved:
        belief = saved["expected_dirt"]
    assert belief.shape == GRID.shape and belief[20, 35] == pytest.approx(20.0, abs=1e-3)
    assert "Traceback" not in replanner.output()


START_POSES = 3


@pytest.mark.timeout(300)
def test_the_same_seed_gives_the_same_path(ros_graph, tmp_path):
    """Two launches of sim and replanning_localizer with the same seeds, the same prior: the same first plan, pose
    for pose, after its first few poses: the route starts at the robot's estimate after its first scan, and which
    scan comes first on a live graph depends on the machine (a loaded fresh-clone run once gave 21 and 23 poses).
    (Its replans depend on when messages arrive; the ROS-free episode runner repeats a whole run exactly:
    test_cleaning_episodes.)"""
    ctx = ros_graph.context
    node = ctx.node("replanning_probe")
    plans = []
    node.create_subscription(Path, "/plan", plans.append, LATCHED)
    prior = node.create_publisher(DirtMap, "/dirt_map", LATCHED)
    prior.publish(_prior_msg(SPOTS))            # latched: each launch gets it when it subscribes
    first = []
    for _ in range(2):
        plans.clear()
        sim, replanner = _start(ros_graph, tmp_path, seed=11)
        replanner.wait_for_output("run started on the prior", 60)
        ros_graph.wait_for(lambda: plans and plans[0].poses, 30, "the first plan")
        first.append(np.array([(p.pose.position.x, p.pose.position.y) for p in plans[0].poses]))
        assert replanner.stop(timeout_s=20.0) == 0, replanner.output()
        assert sim.stop(timeout_s=20.0) == 0, sim.output()
    # The same route from at most START_POSES poses in, to the end.
    a, b = first
    shared = [(i, j) for i in range(START_POSES + 1) for j in range(START_POSES + 1)
              if len(a) - i == len(b) - j and np.allclose(a[i:], b[j:], atol=1e-6)]
    assert shared and len(a) - shared[0][0] > 10, (a.round(2).tolist(), b.round(2).tolist())


@pytest.mark.timeout(120)
@pytest.mark.parametrize("spots, reason", [
    ("9.5,1.0,10", "is off the dirt grid"),
    ("2.05,1.55,10; 2.06,1.56,20", "is on the cell of an earlier spot"),
    ("2.05,1.55,-3", "lambda_0 must be a finite number >= 0"),
    ("2.05,1.55", "a spot is 'x,y,lambda_0'"),
    (";", "no spots given"),
])
def test_dirt_spots_refuses_spots_it_cannot_use(ros_graph, spots, reason):
    process = ros_graph.start_node("cleanbot_sim", "dirt_spots", params_file=CONFIG / "dirt_spots.yaml",
                                   params={"spots": spots})
    ros_graph.wait_for(lambda: not process.is_running(), 60, "dirt_spots to exit")
    assert process.process.returncode == 2 and reason in process.output(), process.output()
    assert "Traceback" not in process.output()

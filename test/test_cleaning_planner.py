"""The cleaning_planner node over topics (issue 14 items 4 and 6): a map and a dirt map in, the ~/plan service's
bounded-dirt and bounded-time runs out, with the plan on `plan` (Path) and its cells on `plan_cells` (MarkerArray)
for RViz; bad requests are answered with their reason and change nothing."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from visualization_msgs.msg import Marker, MarkerArray

from cleanbot_models.grid import GridGeometry
from cleanbot_msgs.msg import DirtMap, WeightedRegion
from cleanbot_msgs.srv import PlanCleaning
from cleanbot_tools.grid_messages import dirt_grid_msg, occupancy_grid_msg
from cleanbot_tools.qos import LATCHED
from helpers import CONFIG

SERVICE = "/cleaning_planner/plan"
DIRT = GridGeometry(0.10, 40, 30)


def _map_cells():
    """4 m x 3 m at 0.05 m: outer walls and a wall at x = 2 with a doorway at y 1.8-2.6."""
    geometry = GridGeometry.covering(0.0, 0.0, 4.0, 3.0, 0.05)
    cells = np.zeros(geometry.shape, np.int8)
    cells[[0, -1], :] = 100
    cells[:, [0, -1]] = 100
    xs, ys = geometry.cell_centres()
    cells[(np.abs(xs - 2.0) < 0.026) & ~((ys > 1.8) & (ys < 2.6))] = 100
    return cells


def _dirt_msg(expected: np.ndarray) -> DirtMap:
    return dirt_grid_msg(DIRT, expected / 3600.0, expected, np.full(DIRT.shape, np.nan), 100.0, 0.0, "map")


def _call(ros_graph, node, request) -> PlanCleaning.Response:
    return ros_graph.context.call(node, PlanCleaning, SERVICE, request)


def _request(policy, **fields) -> PlanCleaning.Request:
    request = PlanCleaning.Request(policy=policy)
    for name, value in fields.items():
        setattr(request, name, value)
    return request


def _start(ros_graph, **params):
    node = ros_graph.context.node("planner_probe")
    paths, markers = [], []
    node.create_subscription(Path, "/plan", paths.append, LATCHED)
    node.create_subscription(MarkerArray, "/plan_cells", markers.append, LATCHED)
    publishers = {"map": node.create_publisher(OccupancyGrid, "/map", LATCHED),
                  "dirt": node.create_publisher(DirtMap, "/dirt_map", LATCHED),
                  "dock": node.create_publisher(PoseStamped, "/dock_pose", LATCHED)}
    planner = ros_graph.start_node("cleanbot_dirt", "cleaning_planner", params_file=CONFIG / "cleaning_planner.yaml",
                                   params={"dock_x": 0.5, "dock_y": 0.5, "speed_m_s": 0.5, **params})
    planner.wait_for_output("waiting for the map", 30)
    return node, planner, publishers, paths, markers


def test_bounded_dirt_and_bounded_time_runs_are_planned_and_shown(ros_graph):
    node, planner, publishers, paths, markers = _start(ros_graph)
    answer = _call(ros_graph, node, _request("bounded_dirt", d_max=9.0))
    assert not answer.success and "no map yet" in answer.message
    publishers["map"].publish(occupancy_grid_msg(_map_cells(), 0.05, (0.0, 0.0), "map"))
    planner.wait_for_output("free places", 10)
    answer = _call(ros_graph, node, _request("bounded_dirt", d_max=9.0))
    assert not answer.success and "no dirt map yet" in answer.message

    expected = np.full(DIRT.shape, 1.0)
    expected[20:24, 30:36] = 12.0          # a dirty patch in the east room, behind the doorway
    publishers["dirt"].publish(_dirt_msg(expected))
    answer = None

    def planned():
        nonlocal answer
        answer = _call(ros_graph, node, _request("bounded_dirt", d_max=9.0))
        return answer.success
    ros_graph.wait_for(planned, 10, "a bounded-dirt plan")
    patch = sorted(r * DIRT.width + c for r in range(20, 24) for c in range(30, 36))
    assert sorted(answer.cells) == patch and answer.unreachable_cells == 0
    route = np.array([[p.pose.position.x, p.pose.position.y] for p in answer.path.poses])
    assert np.linalg.norm(route[0] - (0.5, 0.5)) < 0.1 and np.allclose(route[0], route[-1])
    assert route[:, 1].max() > 1.8           # through the doorway
    assert answer.duration_s == np.float64(answer.length_m / 0.5)
    assert answer.highest_dirt_left == 1.0
    ros_graph.wait_for(lambda: paths and markers, 5, "the plan on plan and plan_cells")
    assert len(paths[-1].poses) == len(answer.path.poses) and paths[-1].header.frame_id == "map"
    cubes = [m for m in markers[-1].markers if m.type == Marker.CUBE_LIST]
    assert markers[-1].markers[0].action == Marker.DELETEALL and len(cubes[0].points) == len(patch)

    # most of the run is the way to the patch and back: 85 % of the whole run's time cleans part of the patch
    tau_max = 0.85 * answer.duration_s
    timed = _call(ros_graph, node, _request("bounded_time", tau_max=tau_max))
    assert timed.success and 0 < len(timed.cells) < len(patch) and timed.duration_s < tau_max, timed.message
    assert set(timed.cells) <= set(patch)    # the dirtiest cells first

    # Fig. 6.3c: weights bring cells in. The 3 x 3 cells of dirt 1 in the rectangle stay out at 300 % (3 x the
    # 95 % quantile 3 of Poisson(1) = 9, not above d_max 9) and come in at 400 %.
    for weight, added in ((3.0, 0), (4.0, 9)):
        region = WeightedRegion(min_x=0.5, min_y=0.5, max_x=0.8, max_y=0.8, weight=weight)
        weighted = _call(ros_graph, node, _request("bounded_dirt", d_max=9.0, regions=[region]))
        assert weighted.success and len(weighted.cells) == len(patch) + added, weighted.message

    # full coverage of the east room only: lanes 0.275 m apart, from the dock and back
    east = WeightedRegion(min_x=2.0, min_y=0.0, max_x=4.0, max_y=3.0, weight=1.0)
    whole = _call(ros_graph, node, _request("full_coverage"))
    part = _call(ros_graph, node, _request("full_coverage", regions=[east]))
    assert whole.success and part.success and "unreachable" not in whole.message, whole.message
    route = np.array([[p.pose.position.x, p.pose.position.y] for p in part.path.poses])
    assert np.allclose(route[0], route[-1]) and 2 * 1.5 < part.length_m < whole.length_m
    free_east = 1.5 * 2.5   # about the free area the robot's centre reaches east of the wall
    assert part.length_m > free_east / 0.275
    assert planner.is_running()


def test_bad_requests_are_answered_with_their_reason_and_change_nothing(ros_graph):
    node, planner, publishers, paths, markers = _start(ros_graph)
    publishers["map"].publish(occupancy_grid_msg(_map_cells(), 0.05, (0.0, 0.0), "map"))
    expected = np.zeros(DIRT.shape)
    expected[20:22, 30:32] = 12.0
    publishers["dirt"].publish(_dirt_msg(expected))
    good = _request("bounded_dirt", d_max=9.0)
    ros_graph.wait_for(lambda: _call(ros_graph, node, good).success, 10, "a first plan")
    ros_graph.wait_for(lambda: paths, 5, "the first plan on plan")
    first = paths[-1]
    for request, reason in [
        (_request("bounded_dirt", d_max=-1.0), "d_max must be a non-negative"),
        (_request("bounded_dirt", d_max=9.0, confidence=1.0), "must lie in (0, 1)"),
        (_request("bounded_dirt", d_max=9.0, confidence=0.0), "must lie in (0, 1)"),
        (_request("bounded_time", tau_max=0.5), "shorter than the way to the dirtiest reachable cell"),
        (_request("bounded_time", tau_max=float("nan")), "tau_max must be a positive"),
        (_request("bounded_dirt", d_max=9.0, weights=[1.0] * 10), "10 weights for a dirt map of 40 x 30"),
        (_request("bounded_dirt", d_max=9.0, regions=[WeightedRegion(min_x=1.0, max_x=0.0, max_y=1.0, weight=2.0)]),
         "max > min"),
        (_request("mop"), "unknown policy 'mop'"),
    ]:
        answer = _call(ros_graph, node, request)
        assert not answer.success and reason in answer.message, (request, answer.message)
    # no reachable dirty cell: the dirt lies inside the wall
    expected = np.zeros(DIRT.shape)
    expected[5:8, 19:21] = 30.0
    publishers["dirt"].publish(_dirt_msg(expected))
    ros_graph.wait_for(lambda: "can be reached" in _call(ros_graph, node, good).message, 10,
                       "the dirt map inside the wall to be refused")
    # a dock inside the wall
    dock = PoseStamped()
    dock.header.frame_id = "map"
    dock.pose.position.x, dock.pose.position.y = 2.0, 1.0
    dock.pose.orientation.w = 1.0
    publishers["dock"].publish(dock)
    planner.wait_for_output("from dock_pose", 10)
    answer = _call(ros_graph, node, _request("bounded_time", tau_max=100.0))
    assert not answer.success and "the dock is not a place the robot can stand" in answer.message
    # bad maps and dirt maps are ignored
    publishers["map"].publish(OccupancyGrid())
    publishers["dirt"].publish(DirtMap())
    planner.wait_for_output("ignored a dirt map", 10)
    assert "ignored the map" in planner.output()
    assert paths[-1] == first and planner.is_running()

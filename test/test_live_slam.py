"""Live SLAM on the simulator (issue 13 item 1), the nodes of config/graphs/live_slam.yaml: sim (apartment,
camera on, best-effort camera topics) -> rgbd_frontend (visual edges, and odometry edges from /odom with the camera
extrinsics from /tf_static) -> graph_backend (online, iSAM2) -> map_builder, while path_follower drives the robot
along a route (started once the frontend has its first vertex). The trajectory of
the camera is scored against the simulator's ground truth (/ground_truth/pose with the same extrinsics) with
the TUM ATE, and map_builder's occupancy grid (exported, then on map/grid) must show free floor and the walls
where the simulator's own map has them."""
from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from cleanbot_msgs.msg import PoseGraphUpdate
from cleanbot_msgs.srv import ExportMap
from cleanbot_slam.convert import pose_to_matrix, stamp_to_s, transform_to_matrix
from cleanbot_slam.evaluation import absolute_trajectory_error
from cleanbot_slam.nodes.qos import POSE_GRAPH_QOS
from cleanbot_slam.transform_tree import TransformTree
from cleanbot_tools.graph import load_graph
from cleanbot_tools.qos import GROUND_TRUTH_POSE, LATCHED, TF_STATIC_SUBSCRIPTION
from helpers import CONFIG

GRAPH = CONFIG / "graphs" / "live_slam.yaml"   # the sample bag's route (bags/README.md), camera 320x240
# Measured on this 2-core machine under load (five runs): ATE 0.7-4.0 cm over the 1.9 m drive with odometry
# noise alpha 0.02 (the odometry alone: 0.9-1.8 cm; at 320x240 the visual edges are off by about 14 mm, so they
# add little to good odometry here). The bound is what a working live pipeline stays under.
ATE_BOUND_M = 0.05
# Share of the grid's occupied cells within NEAR_M of an obstacle of the simulator's map (measured 84-100 %).
OCCUPIED_NEAR_A_WALL, NEAR_M = 0.75, 0.2


def _grid_cells(grid: OccupancyGrid, value: int) -> np.ndarray:
    """(N, 2) x, y of the centres of the cells holding `value`, in the grid's frame."""
    data = np.asarray(grid.data, dtype=np.int16).reshape(grid.info.height, grid.info.width)
    rows, cols = np.nonzero(data == value)
    r = grid.info.resolution
    origin = grid.info.origin.position
    return np.column_stack([origin.x + (cols + 0.5) * r, origin.y + (rows + 0.5) * r])


def test_live_slam_on_the_simulator_tracks_the_camera_and_maps_the_walls(ros_graph, tmp_path):
    graph = {spec.name: spec for spec in load_graph(GRAPH).nodes}
    # Nothing written at exit: the test asks for the grid itself, and stopping stays quick.
    overrides = {"graph_backend": {"save_trajectory_on_exit": "''"}, "map_builder": {"export_on_exit_dir": "''"}}

    def start(name: str):
        extra = [arg for key, value in overrides.get(name, {}).items() for arg in ("-p", f"{key}:={value}")]
        return ros_graph.start_command(name, graph[name].command() + extra)

    # The probe listens before the simulator starts: a vertex from the first camera frames has its ground-truth
    # pose only if /ground_truth/pose was heard from the first step on (in CI, 7 of 92 vertices had none).
    node = ros_graph.context.node("live_slam_probe")
    truths, paths, grids, updates, clocks = [], [], [], [], []
    extrinsics = TransformTree()

    def on_tf_static(msg: TFMessage) -> None:
        for t in msg.transforms:
            extrinsics.set(t.header.frame_id, t.child_frame_id, transform_to_matrix(t.transform))

    # The simulator keeps its ground truth for a subscriber that asks (discovery took up to 2.3 s here).
    node.create_subscription(PoseStamped, "/ground_truth/pose", truths.append, GROUND_TRUTH_POSE)
    node.create_subscription(TFMessage, "/tf_static", on_tf_static, TF_STATIC_SUBSCRIPTION)
    node.create_subscription(Path, "/trajectory", paths.append, LATCHED)
    node.create_subscription(OccupancyGrid, "/map/grid", grids.append, LATCHED)
    node.create_subscription(PoseGraphUpdate, "/pose_graph/updates", updates.append, POSE_GRAPH_QOS)
    node.create_subscription(Clock, "/clock", clocks.append, 10)
    true_maps: list[OccupancyGrid] = []
    node.create_subscription(OccupancyGrid, "/map", true_maps.append, LATCHED)
    start("sim")
    start("graph_backend")
    map_builder = start("map_builder")
    frontend = start("rgbd_frontend")
    # The frontend's first vertex must come from the live camera, before the robot moves (the sim's camera
    # publishes best effort; reliable subscriptions got nothing, issue 13).
    ros_graph.wait_for(lambda: updates, 60, "the frontend's first vertex from the simulator's camera")
    begin = time.monotonic()
    drive = start("path_follower")
    ros_graph.wait_for(lambda: not drive.is_running(), 120, "path_follower to reach the last waypoint")
    assert drive.stop() == 0, drive.output()   # it ended by itself: stopped, not dead, for the waits below
    end_s = stamp_to_s(clocks[-1].clock)
    # Online: the trajectory follows every frame; wait until it has caught up with the end of the drive.
    ros_graph.wait_for(lambda: paths and stamp_to_s(paths[-1].poses[-1].header.stamp) >= end_s, 60,
                       "the trajectory to reach the end of the drive")
    drive_wall_s = time.monotonic() - begin
    trajectory = paths[-1]
    ros_graph.wait_for(lambda: extrinsics.lookup("base_link", "camera_rgb_optical_frame") is not None, 10,
                       "the camera extrinsics on /tf_static")
    base_from_camera = extrinsics.lookup("base_link", "camera_rgb_optical_frame")

    truth_stamps = np.array([stamp_to_s(t.header.stamp) for t in truths])
    truth_cameras = np.array([pose_to_matrix(t.pose) @ base_from_camera for t in truths])
    stamps = np.array([stamp_to_s(p.header.stamp) for p in trajectory.poses])
    poses = np.array([pose_to_matrix(p.pose) for p in trajectory.poses])
    start_s = stamps[0]
    ate = absolute_trajectory_error(truth_stamps, truth_cameras, stamps, poses, max_difference=0.005)
    # The same vertices at their wheel-odometry poses: what SLAM has to improve on.
    odometry = [(stamp_to_s(u.nodes[0].stamp), pose_to_matrix(u.nodes[0].odom_pose)) for u in list(updates)
                if u.nodes[0].has_odom_pose and stamp_to_s(u.nodes[0].stamp) <= stamps[-1]]
    odometry_ate = absolute_trajectory_error(truth_stamps, truth_cameras, np.array([s for s, _ in odometry]),
                                             np.array([p for _, p in odometry]), max_difference=0.005)
    frames_expected = (end_s - start_s) * graph["sim"].parameter_values["camera_rate_hz"]
    travelled = np.linalg.norm(np.diff(ate.ground_truth_positions, axis=0), axis=1).sum()
    print(f"live SLAM: {len(stamps)} vertices over {end_s - start_s:.1f} s simulated ({frames_expected:.0f} frames "
          f"published), {travelled:.2f} m travelled, ATE {ate.rmse_m * 100:.2f} cm RMSE "
          f"(max {ate.max_m * 100:.2f} cm; odometry alone {odometry_ate.rmse_m * 100:.2f} cm), "
          f"drive and SLAM {drive_wall_s:.1f} s wall")
    assert travelled > 1.5
    # Every vertex the probe could score (stamped from its first ground-truth message on) has a true pose.
    scorable = int(np.count_nonzero(stamps >= truth_stamps[0] - 0.005))
    assert scorable > 0.9 * len(stamps), (scorable, len(stamps), truth_stamps[0], stamps[:5])
    assert ate.pairs >= 0.95 * scorable and len(stamps) > 0.5 * frames_expected, (ate.pairs, scorable, len(stamps),
                                                                                  frames_expected)
    assert ate.rmse_m < ATE_BOUND_M, ate.rmse_m

    response = ros_graph.context.call(node, ExportMap, "/map_builder/export_map",
                                      ExportMap.Request(kind="occupancy_grid", path=str(tmp_path / "grid.yaml")), 120)
    assert response.success, response.message + "\n" + map_builder.output()
    ros_graph.wait_for(lambda: grids and true_maps, 30, "map/grid and the simulator's /map")
    grid = grids[-1]
    free, occupied = _grid_cells(grid, 0), _grid_cells(grid, 100)
    assert len(free) > 100 and len(occupied) > 20, (len(free), len(occupied))
    # The SLAM map is the odometry frame at the start; the ATE's alignment takes it into the simulator's map.
    planar = ate.alignment[:2, :2]
    occupied_in_world = occupied @ planar.T + ate.alignment[:2, 3]
    obstacles = _grid_cells(true_maps[-1], 100)
    nearest = np.min(np.linalg.norm(occupied_in_world[:, None, :] - obstacles[None, :, :], axis=2), axis=1)
    near_share = float(np.mean(nearest <= NEAR_M))
    print(f"occupancy grid {grid.info.width}x{grid.info.height}: {len(free)} free, {len(occupied)} occupied cells, "
          f"{100 * near_share:.0f} % of them within {NEAR_M} m of a true obstacle; {response.message}")
    assert near_share >= OCCUPIED_NEAR_A_WALL, near_share
    assert "[ERROR]" not in frontend.output(), "a normal live start logs no error (issue 13 item 5)"

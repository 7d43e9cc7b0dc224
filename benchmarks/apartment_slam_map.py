r"""Occupancy grid of the whole simulated apartment, mapped by our own RGB-D SLAM: the stand-in for the maps of
thesis Fig. 7.5, which were "recorded using the real robot".

    PYTHONPATH=$(echo src/cleanbot_{dirt,coverage,models,tools,sim,slam} | tr ' ' :) \
        .venv/bin/python benchmarks/apartment_slam_map.py [--out config/scenarios/maps/apartment_slam.yaml] \
        [--camera-rate 8] [--frames 1120] [--odom-noise 0.1] [--seed 0] [--predecessors 16] [--map-every 3]

1. The simulated vacuum robot (640x480 RGB-D camera, noisy wheel odometry) drives from its start through the
   living room, the entrance hall and the kitchen and back, turning on the spot once in every room and twice in
   the living room (robot_slam.record_sequence, the one simulator drive loop).
2. robot_slam's frontend and backend (ORB, visual + odometry edges, odometry gate, LM) estimate the camera
   trajectory, matching each frame with 16 predecessors and 1000 RANSAC iterations (the frontend's defaults: 8,
   200) and with no robust kernel (the backend's default); the motion model and the keypoint noise are calibrated
   on robot_slam's validation drive, as robot_slam does.
3. SLAM's frame is the odometry frame at the first frame. The estimate is put into the scenario's world frame by
   the robot's known start (the first ground-truth camera pose), as a user aligns a recorded map, and onto the
   floor plane (SLAM's x, y and yaw; the camera's mounted height, roll and pitch). The OctoMap is ray-cast at
   those poses with map_builder's defaults (config/map_builder.yaml) and projected to the 2D grid, which is then
   axis-aligned in the world: its map_server origin has yaw 0.
4. The grid is written in the map_server format (--out, + .pgm), read back and compared with the scenario's own
   raster (cleanbot_sim.occupancy): the share of the true walls marked occupied within one cell (all walls, and
   those not hidden behind furniture), the share of the occupied cells within one cell of a true obstacle, the
   share of the true free floor known to be free, and the free width of each doorway.
Writes results/apartment_slam_map/summary.json and overlay.png beside those figures, and the camera trajectories
(TUM files, world frame): estimate_world.txt (as mapped) and groundtruth.txt.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from robot_slam import VALIDATION, calibrate_motion_model, calibrate_pixel_sigma, record_sequence  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results" / "apartment_slam_map"
VALIDATION_S = 24.0    # robot_slam's validation drive: 120 frames at 5 Hz
# The three doorways of config/scenarios/apartment.yaml, as the ends of the gap in the wall.
DOORWAYS = {"living room | kitchen": ((5.0, 1.0), (5.0, 1.9)),
            "living room | hall": ((5.0, 4.0), (5.0, 4.9)),
            "kitchen | hall": ((6.5, 3.0), (7.4, 3.0))}
# Wall cells this close to a piece of furniture stand behind it (the sofa 5 cm from the north wall, the cabinets
# and the wardrobe against theirs): no camera on the floor sees them.
HIDDEN_BEHIND_FURNITURE_M = 0.15


def turn_on_the_spot(centre, heading_rad: float, radius_m: float = 0.15, points: int = 8) -> list:
    """Waypoints round a small ring about centre, the first one ahead in the heading: the waypoint follower has no
    goal for a pure rotation, and turns towards each ring point in turn, so the robot looks all round."""
    angles = heading_rad + 2 * np.pi * np.arange(points + 1) / points
    return [(round(centre[0] + radius_m * math.cos(a), 3), round(centre[1] + radius_m * math.sin(a), 3))
            for a in angles]


def apartment_drive(start=(1.0, 1.0)) -> list:
    """Waypoints through all three rooms, at least 0.3 m from walls and furniture (robot radius 0.17 m), through the
    middle of each doorway, with a full turn where a room's walls are all within the camera's 4 m range."""
    route = [
        ("go", (2.0, 1.0)),                        # straight ahead first: SLAM's anchor, the first frame, is
        ("spin", (2.5, 2.0)),                      # then tied to the next by visual edges; living room, south
        ("go", (4.0, 3.0)), ("spin", (3.8, 4.9)),  # east of the table legs (x 2..3), north half: sofa, north wall
        ("go", (4.5, 4.45)), ("go", (5.5, 4.45)),  # doorway y 4.0-4.9
        ("spin", (6.3, 4.5)),                      # entrance hall; wardrobe at x >= 7.45
        ("go", (6.95, 3.6)), ("go", (6.95, 2.4)),  # doorway x 6.5-7.4
        ("spin", (6.4, 1.6)),                      # kitchen; cabinets up to y 0.65
        ("go", (5.5, 1.45)), ("go", (4.5, 1.45)),  # doorway y 1.0-1.9
        ("spin", (1.2, 3.2)),                      # living room, west: west wall and the sofa's side
        ("go", (1.2, 1.5)),                        # back near the start, for loop closures
    ]
    waypoints, previous = [], start
    for kind, point in route:
        if kind == "spin":
            heading = math.atan2(point[1] - previous[1], point[0] - previous[0])
            waypoints += turn_on_the_spot(point, heading)
        else:
            waypoints.append(point)
        previous = waypoints[-1]
    return waypoints


DRIVE = apartment_drive()


def without_final_standstill(sequence):
    """The frames up to the first one at the end of the drive: record_sequence keeps filming the parked robot
    until it has its frames, and those frames add nothing to the map."""
    last = len(sequence) - 1
    while last > 0 and np.allclose(sequence[last - 1][4], sequence[-1][4]):
        last -= 1
    return sequence[:last + 1]


def slam_trajectory(sequence, camera, extrinsics, model, pixel_sigma: float, seed: int, ransac_iterations: int,
                    predecessors: int):
    """The optimised camera pose of every frame (SLAM frame) and the edge counts: robot_slam's visual + odometry
    estimate, kept as poses because the map is built from them."""
    from tqdm import tqdm

    from cleanbot_slam.candidates import CandidatePolicy
    from cleanbot_slam.frontend import FrontendConfig, OdometrySample, PinholeIntrinsics, RgbdFrontend
    from cleanbot_slam.pose_graph import KIND_IDENTITY, KIND_VISUAL, PoseGraph

    config = FrontendConfig(odometry=model, seed=seed, pixel_sigma=pixel_sigma, ransac_iterations=ransac_iterations,
                            candidates=CandidatePolicy(predecessors=predecessors))
    frontend = RgbdFrontend(PinholeIntrinsics(camera.fx, camera.fy, camera.cx, camera.cy), config)
    graph, counts = PoseGraph(), {"visual": 0, "identity": 0}
    for stamp, rgb, depth, odom, _ in tqdm(sequence, desc="SLAM frontend", file=sys.stderr):
        result = frontend.add_frame(stamp, rgb, depth, OdometrySample(odom, extrinsics))
        graph.add_vertex(result.index, stamp, result.initial_pose)
        for edge in result.edges:
            graph.add_edge(edge)
            counts["visual"] += edge.kind == KIND_VISUAL
            counts["identity"] += edge.kind == KIND_IDENTITY
    counts["gated"] = frontend.gated_edges
    frontend.close()
    # No robust kernel (graph_backend's default): on this drive DCS also discounts the odometry edges of the
    # turns on the spot, whose errors are large, and lets the wrong visual edges that pass the gate bend the
    # trajectory (measured at 8 Hz, seed 0: start-aligned RMSE 0.26 m with DCS, 0.08 m without).
    optimised = graph.optimise("none")
    return [optimised.poses[i] for i in range(len(sequence))], counts


def world_from_slam(first_true_pose: np.ndarray, first_estimated_pose: np.ndarray) -> np.ndarray:
    """The rigid transform that puts the estimated first camera pose on the known one (the robot's start)."""
    return first_true_pose @ np.linalg.inv(first_estimated_pose)


def on_the_floor_plane(camera_poses, base_from_camera: np.ndarray) -> list:
    """The camera poses of a floor robot at the estimated x, y and yaw of its base, with the camera's mounted height,
    roll and pitch. SLAM estimates all six degrees of freedom, and a tilt of 1.75 degrees (this drive's largest)
    lifts the floor 9 cm at 3 m, into the robot's height band of the grid."""
    camera_from_base = np.linalg.inv(base_from_camera)
    planar = []
    for pose in camera_poses:
        base = pose @ camera_from_base
        yaw = math.atan2(base[1, 0], base[0, 0])
        on_floor = np.eye(4)
        on_floor[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
        on_floor[:2, 3] = base[:2, 3]
        planar.append(on_floor @ base_from_camera)
    return planar


def map_builder_defaults() -> dict:
    from cleanbot_tools.params_file import validate_params_file
    return validate_params_file(ROOT / "config" / "map_builder.yaml")["/**"]["ros__parameters"]


def slam_grid(sequence, poses, camera, params: dict, resolution_m: float):
    """map_builder's occupancy grid of these frames at these poses: OctoMap by ray casting, projected between
    grid_min_z_m and grid_max_z_m of the poses' z axis."""
    from tqdm import tqdm

    from cleanbot_slam import maps
    from cleanbot_slam.frontend import PinholeIntrinsics

    frames = [(rgb, depth) for _, rgb, depth, _, _ in sequence]
    tree = maps.octomap(tqdm(frames, desc="OctoMap", file=sys.stderr), poses,
                        PinholeIntrinsics(camera.fx, camera.fy, camera.cx, camera.cy),
                        params["octomap_resolution_m"], params["max_range_m"], params["octomap_pixel_stride"])
    return maps.occupancy_grid(tree, resolution_m, params["grid_min_z_m"], params["grid_max_z_m"])


def _near(mask: np.ndarray, cells: int = 1) -> np.ndarray:
    """The cells within `cells` cells (Chebyshev distance) of the mask's cells."""
    from scipy.ndimage import binary_dilation
    return binary_dilation(mask, np.ones((2 * cells + 1, 2 * cells + 1), bool))


def on_common_canvas(geometry, cells, truth_geometry, *truth_masks):
    """The map's cells and the true masks on one grid covering both (the same resolution, origins on the same
    lattice); cells off the map are unknown, off the scenario's raster not true."""
    from cleanbot_models.occupancy_map_file import UNKNOWN
    resolution = truth_geometry.resolution_m
    offset = np.array([geometry.origin_x_m - truth_geometry.origin_x_m,
                       geometry.origin_y_m - truth_geometry.origin_y_m]) / resolution
    if not np.allclose(offset, np.round(offset), atol=1e-6) or not math.isclose(geometry.resolution_m, resolution):
        raise ValueError(f"the map's cells ({geometry}) do not lie on the scenario raster's ({truth_geometry})")
    col, row = np.round(offset).astype(int)
    low_col, low_row = min(col, 0), min(row, 0)
    width = max(col + geometry.width, truth_geometry.width) - low_col
    height = max(row + geometry.height, truth_geometry.height) - low_row
    canvas = np.full((height, width), UNKNOWN, np.int8)
    canvas[row - low_row:row - low_row + geometry.height, col - low_col:col - low_col + geometry.width] = cells
    placed = []
    for mask in truth_masks:
        full = np.zeros((height, width), bool)
        full[-low_row:-low_row + truth_geometry.height, -low_col:-low_col + truth_geometry.width] = mask
        placed.append(full)
    origin = (truth_geometry.origin_x_m + low_col * resolution, truth_geometry.origin_y_m + low_row * resolution)
    return canvas, placed, origin


def doorway_free_width_m(free: np.ndarray, start, end, origin, resolution_m: float) -> float:
    """The longest stretch of known-free cells on the wall line across a doorway, jambs included, in metres."""
    (x0, y0), (x1, y1) = start, end
    t = np.linspace(-0.5, 1.5, 400)        # half the doorway's width beyond each jamb
    cols = np.floor((x0 + t * (x1 - x0) - origin[0]) / resolution_m).astype(int)
    rows = np.floor((y0 + t * (y1 - y0) - origin[1]) / resolution_m).astype(int)
    cells = list(dict.fromkeys(zip(rows.tolist(), cols.tolist())))   # in order along the line, once each
    longest = run = 0
    for row, col in cells:
        inside = 0 <= row < free.shape[0] and 0 <= col < free.shape[1]
        run = run + 1 if inside and free[row, col] else 0
        longest = max(longest, run)
    return longest * resolution_m


def compare_with_scenario(map_path: Path, scenario, resolution_m: float) -> tuple[dict, tuple]:
    """The map as read back from disk against the scenario's raster of the same solids the simulator has:
    (figures, (canvas, true obstacles, canvas origin) for the overlay)."""
    from cleanbot_models.occupancy_map_file import FREE, OCCUPIED, read_occupancy_grid
    from cleanbot_sim.occupancy import occupancy_grid

    geometry, cells = read_occupancy_grid(map_path)
    truth_geometry, truth = occupancy_grid(scenario, resolution_m)
    _, walls = occupancy_grid(replace(scenario, boxes=()), resolution_m)
    canvas, (obstacles, wall_mask, floor), origin = on_common_canvas(
        geometry, cells, truth_geometry, truth == OCCUPIED, walls == OCCUPIED, truth == FREE)
    occupied, free = canvas == OCCUPIED, canvas == FREE
    near_occupied, near_obstacle = _near(occupied), _near(obstacles)
    furniture = obstacles & ~wall_mask
    visible_walls = wall_mask & ~_near(furniture, round(HIDDEN_BEHIND_FURNITURE_M / resolution_m))
    furniture_faces = furniture & _near(floor)
    figures = {
        "walls_occupied_within_one_cell": float(near_occupied[wall_mask].mean()),
        "visible_walls_occupied_within_one_cell": float(near_occupied[visible_walls].mean()),
        "occupied_within_one_cell_of_obstacle": float(near_obstacle[occupied].mean()) if occupied.any() else 0.0,
        "free_floor_known_free": float(free[floor].mean()),
        "free_floor_occupied_away_from_obstacles": float((occupied & ~near_obstacle)[floor].mean()),
        "furniture_faces_occupied_within_one_cell": float(near_occupied[furniture_faces].mean()),
        "doorway_free_width_m": {name: round(doorway_free_width_m(free, start, end, origin, resolution_m), 3)
                                 for name, (start, end) in DOORWAYS.items()},
        "map_cells": [geometry.width, geometry.height],
        "map_origin": [geometry.origin_x_m, geometry.origin_y_m],
    }
    return figures, (canvas, obstacles, origin)


def write_overlay(path: Path, canvas, obstacles, origin, resolution_m: float, true_xy, estimated_xy) -> None:
    """True obstacles vs the SLAM map, with both trajectories of the camera."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from cleanbot_models.occupancy_map_file import FREE, OCCUPIED
    from cleanbot_tools.files import save_figure_png

    image = np.full(canvas.shape + (3,), 0.82)                  # unknown: grey
    image[canvas == FREE] = 1.0                                  # known free: white
    image[obstacles] = (0.35, 0.55, 0.95)                        # true obstacle, not mapped: blue
    image[canvas == OCCUPIED] = (0.9, 0.2, 0.15)                 # mapped, not a true obstacle: red
    image[(canvas == OCCUPIED) & obstacles] = (0.1, 0.1, 0.1)    # mapped true obstacle: black
    height, width = canvas.shape
    extent = (origin[0], origin[0] + width * resolution_m, origin[1], origin[1] + height * resolution_m)
    figure = Figure(figsize=(10, 7.8))
    axes = figure.add_subplot()
    axes.imshow(image, origin="lower", extent=extent, interpolation="nearest")
    axes.plot(*np.asarray(true_xy).T, color="green", lw=1.0, label="true camera path")
    axes.plot(*np.asarray(estimated_xy).T, color="magenta", lw=1.0, ls="--", label="SLAM camera path (world frame)")
    axes.set_title("apartment: SLAM map vs scenario (black: both, red: SLAM only, blue: truth only, grey: unknown)")
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.legend(loc="upper left", fontsize=8)
    axes.set_aspect("equal")
    figure.tight_layout()
    save_figure_png(figure, path)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "config" / "scenarios" / "maps" / "apartment_slam.yaml"),
                        help="map_server YAML to write (the .pgm goes beside it)")
    # 8 Hz, not 4: at 4 Hz (seed 0) the start-aligned RMSE was 0.20 m at best, the frames of the turns on the spot
    # 21 degrees apart and most without a visual edge; at 8 Hz 0.06 m.
    parser.add_argument("--camera-rate", type=float, default=8.0, help="frames per simulated second")
    parser.add_argument("--frames", type=int, default=1120,
                        help="frames to record at most (the drive takes about 1095 at 8 Hz; the rest is cut)")
    parser.add_argument("--odom-noise", type=float, default=0.1, help="alpha1..4 of the simulated odometry per step")
    parser.add_argument("--seed", type=int, default=0, help="seed of the odometry noise and of the SLAM")
    # The apartment's posters and tiles repeat: 10-60 % of the matches between consecutive frames are right, and
    # with 200 RANSAC iterations (the frontend's default) many such pairs get no edge (8 Hz: 0.074 m -> 0.060 m).
    parser.add_argument("--ransac-iterations", type=int, default=1000, help="RANSAC iterations of the frontend")
    # Half the frames of a turn on the spot get no edge to the frame before; 8 predecessors (the default) reach
    # back 1 s at 8 Hz, 16 bridge the turns (cached drive, seed 0: start-aligned RMSE 0.066 m -> 0.028 m).
    parser.add_argument("--predecessors", type=int, default=16, help="frames before each one it is matched with")
    # Frames 1/8 s apart overlap almost wholly; every third keeps the OctoMap's ray casting to a third.
    parser.add_argument("--map-every", type=int, default=3, help="ray-cast every n-th frame into the OctoMap")
    parser.add_argument("--resolution", type=float, default=0.05, help="cell size of the grid (m)")
    return parser


def main() -> int:
    args = build_parser().parse_args()
    from cleanbot_models.occupancy_map_file import write_occupancy_grid
    from cleanbot_models.scenario import find_scenario
    from cleanbot_slam.evaluation import absolute_trajectory_error
    from cleanbot_tools.ament import ensure_ament_prefix
    from cleanbot_tools.files import atomic_write
    from cleanbot_tools.tum import write_tum_trajectory
    ensure_ament_prefix()

    began = time.perf_counter()
    seconds = {}
    validation_frames = round(VALIDATION_S * args.camera_rate)
    print(f"recording robot_slam's validation drive ({validation_frames} frames)", file=sys.stderr)
    validation, camera, extrinsics = record_sequence("apartment", VALIDATION, validation_frames, args.camera_rate,
                                                     args.odom_noise, args.seed + 1000)
    model, pixel_sigma = calibrate_motion_model(validation, extrinsics), calibrate_pixel_sigma(validation, camera)
    del validation
    seconds["calibration"] = time.perf_counter() - began
    print(f"calibrated: odometry alphas {model.alpha1:.3g}, keypoint noise {pixel_sigma:g} px; recording the "
          f"apartment drive ({len(DRIVE)} waypoints, at most {args.frames} frames)", file=sys.stderr)
    stage = time.perf_counter()
    recorded, camera, extrinsics = record_sequence("apartment", DRIVE, args.frames, args.camera_rate,
                                                   args.odom_noise, args.seed)
    sequence = without_final_standstill(recorded)
    del recorded
    drive_end_m = float(np.linalg.norm((sequence[-1][4] @ np.linalg.inv(extrinsics))[:2, 3] - DRIVE[-1]))
    seconds["recording"] = time.perf_counter() - stage
    print(f"recorded {len(sequence)} frames in {seconds['recording']:.0f} s", file=sys.stderr)
    if drive_end_m > 0.1:
        print(f"warning: the frames ran out {drive_end_m:.2f} m before the end of the drive; raise --frames",
              file=sys.stderr)

    stage = time.perf_counter()
    estimate, counts = slam_trajectory(sequence, camera, extrinsics, model, pixel_sigma, args.seed,
                                       args.ransac_iterations, args.predecessors)
    seconds["slam"] = time.perf_counter() - stage
    stamps, truth = [s for s, *_ in sequence], [t for *_, t in sequence]
    ate = absolute_trajectory_error(stamps, truth, stamps, estimate)
    to_world = world_from_slam(truth[0], estimate[0])
    in_world = on_the_floor_plane([to_world @ pose for pose in estimate], extrinsics)
    start_aligned = np.linalg.norm(np.array([p[:3, 3] for p in in_world]) - np.array([t[:3, 3] for t in truth]),
                                   axis=1)
    start_aligned_rmse = float(np.sqrt(np.mean(start_aligned**2)))
    write_tum_trajectory(RESULTS / "estimate_world.txt", stamps, in_world)
    write_tum_trajectory(RESULTS / "groundtruth.txt", stamps, truth)
    print(f"SLAM: ATE {ate.rmse_m:.3f} m RMSE; aligned at the start only, on the floor plane, "
          f"{start_aligned_rmse:.3f} m RMSE, {start_aligned.max():.3f} m at most", file=sys.stderr)

    stage = time.perf_counter()
    params = map_builder_defaults()
    grid, origin = slam_grid(sequence[::args.map_every], in_world[::args.map_every], camera, params,
                             args.resolution)
    seconds["octomap"] = time.perf_counter() - stage
    origin = (round(origin[0], 9), round(origin[1], 9))   # whole cells; the YAML need not say -0.30000000000000004
    out = Path(args.out)
    write_occupancy_grid(grid, origin, args.resolution, out)

    figures, (canvas, obstacles, canvas_origin) = compare_with_scenario(out, find_scenario("apartment"),
                                                                        args.resolution)
    write_overlay(RESULTS / "overlay.png", canvas, obstacles, canvas_origin, args.resolution,
                  [t[:2, 3] for t in truth], [p[:2, 3] for p in in_world])
    seconds["total"] = time.perf_counter() - began
    summary = {
        "map": str(out), "args": vars(args), "frames": len(sequence),
        "frames_in_octomap": len(in_world[::args.map_every]),
        "waypoints": DRIVE, "drive_end_to_last_waypoint_m": drive_end_m,
        "ate_rmse_m": ate.rmse_m, "ate_max_m": ate.max_m,
        "start_aligned_rmse_m": start_aligned_rmse, "start_aligned_max_m": float(start_aligned.max()),
        "calibrated_alpha": model.alpha1, "calibrated_pixel_sigma": pixel_sigma, "edges": counts,
        "octomap": {k: params[k] for k in ("octomap_resolution_m", "octomap_pixel_stride", "max_range_m",
                                           "grid_min_z_m", "grid_max_z_m")},
        **figures, "seconds": seconds,
    }
    with atomic_write(RESULTS / "summary.json") as handle:
        json.dump(summary, handle, indent=2, default=float)
    print(f"wrote {out} ({grid.shape[1]}x{grid.shape[0]} cells, origin {origin}), {RESULTS / 'summary.json'}, "
          f"{RESULTS / 'overlay.png'}")
    print(f"frames {len(sequence)}, ATE {ate.rmse_m:.3f} m, walls occupied within one cell "
          f"{figures['walls_occupied_within_one_cell']:.1%} (not hidden behind furniture "
          f"{figures['visible_walls_occupied_within_one_cell']:.1%}), occupied cells within one cell of an obstacle "
          f"{figures['occupied_within_one_cell_of_obstacle']:.1%}, free floor known free "
          f"{figures['free_floor_known_free']:.1%}, wall time {seconds['total']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

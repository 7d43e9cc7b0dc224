"""record_tum_bag: drive the simulated vacuum robot along waypoints and record a bag in the TUM RGB-D layout.

    ros2 run cleanbot_sim record_tum_bag --output bags/sim_apartment --frames 60 --waypoints 2.5,1.0 2.5,2.0

Writes <output>/<name>.bag (ROS 1, TUM topics, see tum_bag.py) and <output>/groundtruth.txt (TUM trajectory
of the camera's optical frame at every simulation step, so it covers every frame), plus rgb.txt-style
bookkeeping in the log. The simulation is the sim node's (VacuumSimulation), run as fast as possible.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cleanbot_models.odometry_motion_model import OdometryMotionModel
from cleanbot_models.scenario import find_scenario
from cleanbot_models.steering import FollowerGains, follow_command
from cleanbot_sim.camera import CameraIntrinsics
from cleanbot_sim.tum_bag import Transform, TumBagWriter
from cleanbot_sim.vacuum import VacuumConfig, VacuumSimulation
from cleanbot_tools.errors import UserError
from cleanbot_tools.tum import write_tum_trajectory


def _waypoint(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a waypoint is 'x,y' in metres, got '{text}'") from None
    return x, y


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="record_tum_bag", description=__doc__.split("\n\n")[0])
    parser.add_argument("--output", required=True, help="folder for the bag and groundtruth.txt")
    parser.add_argument("--name", default="sim", help="bag file name without .bag")
    parser.add_argument("--scenario", default="apartment", help="scenario name or YAML file")
    parser.add_argument("--scenario-dir", default="", help="extra folder searched for scenarios")
    parser.add_argument("--waypoints", type=_waypoint, nargs="+", default=[(2.5, 1.0), (3.0, 2.0)],
                        help="x,y waypoints in the map frame")
    parser.add_argument("--frames", type=int, default=60, help="camera frames to record (the drive stops there)")
    parser.add_argument("--camera-rate", type=float, default=30.0, help="frames per simulated second (TUM: 30)")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--speed", type=float, default=0.3, help="cruise speed in m/s")
    parser.add_argument("--odom-noise", type=float, default=0.0, help="alpha1..alpha4 of the odometry noise")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--start-time", type=float, default=1_700_000_000.0,
                        help="stamp of simulated time zero (TUM bags carry wall-clock stamps)")
    parser.add_argument("--compression", choices=("bz2", "lz4", "none"), default="bz2")
    return parser


def record(args: argparse.Namespace, out=sys.stderr) -> dict:
    if args.frames < 1 or args.camera_rate <= 0:
        raise UserError("--frames and --camera-rate must be positive")
    scenario = find_scenario(args.scenario, [args.scenario_dir])
    intrinsics = CameraIntrinsics.from_vertical_fov(args.width, args.height, 45.6)
    noise = OdometryMotionModel.with_alphas(*([args.odom_noise] * 4))
    # Three simulation steps per frame: frames come at an even rate, ground truth three times as often.
    sim = VacuumSimulation(scenario, VacuumConfig(rate_hz=3 * args.camera_rate, camera=intrinsics,
                                                  odometry_noise=noise), args.seed)
    gains = FollowerGains(linear_speed_m_s=args.speed)
    frames = sim.config.frames
    output = Path(args.output)
    bag_path = output / f"{args.name}.bag"
    stamps, truth = [], []
    began = time.perf_counter()
    with TumBagWriter(bag_path, args.compression) as bag, tqdm(total=args.frames, desc="frames", file=out) as bar:
        for step in drive_along(sim, args.waypoints, gains, args.camera_rate, args.frames):
            t = args.start_time + step.time_s
            stamps.append(t)
            truth.append(step.camera_pose)
            bag.write_odometry(t, sim.odom_pose, sim.velocity, frames.odom, frames.base)
            if step.rgb is not None:
                bag.write_transforms(
                    t,
                    [
                        Transform(frames.odom, frames.base, planar_pose(sim.odom_pose)),
                        Transform(frames.base, frames.camera_link, frames.base_from_camera_link()),
                        Transform(frames.camera_link, frames.optical, frames.camera_link_from_optical()),
                    ],
                )
                bag.write_frame(t, step.rgb, step.depth, intrinsics, frames.optical)
                bar.update(1)
    write_tum_trajectory(output / "groundtruth.txt", stamps, truth)
    sim.close()
    summary = {"bag": str(bag_path), "bytes": bag_path.stat().st_size, "counts": dict(bag.counts),
               "seconds_simulated": sim.time_s, "seconds_wall": time.perf_counter() - began,
               "distance_m": sim.distance_m, "ground_truth_poses": len(stamps)}
    return summary


def planar_pose(pose) -> np.ndarray:
    """(x, y, yaw) on the floor -> 4x4."""
    x, y, yaw = pose
    matrix = np.eye(4)
    matrix[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    matrix[:2, 3] = (x, y)
    return matrix


@dataclass
class DriveStep:
    time_s: float
    camera_pose: np.ndarray        # true pose of the optical frame in the map
    odom_pose: tuple               # (x, y, yaw) of base_link in odom, with the odometry noise
    rgb: np.ndarray | None = None  # set on the steps a frame is due
    depth: np.ndarray | None = None


def drive_along(sim: VacuumSimulation, waypoints, gains: FollowerGains, camera_rate_hz: float, frames: int):
    """Drive the simulated robot through the waypoints, yielding every simulation step and a camera frame at
    camera_rate_hz, until `frames` frames are taken (the robot stops at the last waypoint and keeps filming).
    The one drive loop of the recorder and the robot-SLAM benchmark."""
    period, next_frame, waypoint, taken = 1.0 / camera_rate_hz, 0.0, 0, 0
    while taken < frames:
        if waypoint < len(waypoints):
            v, w, reached = follow_command(sim.pose, waypoints[waypoint], gains)
            waypoint += reached
            sim.set_command(v, w)
        else:
            sim.set_command(0.0, 0.0)
        sim.step()
        step = DriveStep(sim.time_s, sim.camera_pose(), tuple(sim.odom_pose))
        if sim.time_s + 1e-9 >= next_frame:
            next_frame += period
            step.rgb, step.depth = sim.render()
            taken += 1
        yield step


def main(argv: list[str] | None = None) -> int:
    from cleanbot_tools.ament import ensure_ament_prefix
    ensure_ament_prefix()
    args = build_parser().parse_args(argv)
    try:
        summary = record(args)
    except (UserError, ValueError, OSError) as exc:
        print(f"record_tum_bag: error: {exc}", file=sys.stderr)
        return 2
    counts = ", ".join(f"{topic} {n}" for topic, n in sorted(summary["counts"].items()))
    print(
        f"wrote {summary['bag']} ({summary['bytes'] / 1e6:.1f} MB): {counts}; "
        f"robot drove {summary['distance_m']:.2f} m in {summary['seconds_simulated']:.2f} s simulated "
        f"({summary['seconds_wall']:.1f} s wall); "
        f"{summary['ground_truth_poses']} ground-truth poses in groundtruth.txt"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark: simulated seconds per wall second of the vacuum scenario, without and with the RGB-D camera.

    .venv/bin/python benchmarks/sim_speed.py [--seconds 10] [--camera-rate 30] [--seed 0]

Runs the simulation the sim node runs (VacuumSimulation at 50 Hz, laser at 10 Hz, dirt sensor at 10 Hz) and
turns every camera frame into its ROS messages, as the node does, but publishes nothing: the figure is the
simulator's own cost. Render cost dominates (pybullet's CPU renderer, see ../shared/docs/dependencies.md).
Prints a table and writes results/benchmarks/sim_speed.json.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).parent))
from common import machine, versions, write_result  # noqa: E402

from cleanbot_models.scenario import find_scenario
from cleanbot_models.steering import FollowerGains, follow_command
from cleanbot_sim.camera import CameraIntrinsics
from cleanbot_sim.vacuum import VacuumConfig, VacuumSimulation
from cleanbot_tools.ament import ensure_ament_prefix
from cleanbot_tools.images import image_to_msg
from cleanbot_tools.stamps import s_to_stamp

SQUARE = [(3.0, 1.0), (3.0, 2.5), (1.0, 2.5), (1.0, 1.0)]


def run(scenario, camera: CameraIntrinsics | None, camera_rate_hz: float, seconds: float, seed: int) -> dict:
    sim = VacuumSimulation(scenario, VacuumConfig(camera=camera), seed)
    gains, waypoint = FollowerGains(), 0
    next_scan = next_dirt = next_frame = 0.0
    frames = 0
    steps = int(round(seconds * sim.config.rate_hz))
    start = time.perf_counter()
    for _ in tqdm(range(steps), desc=f"camera {camera.width}x{camera.height}" if camera else "no camera",
                  leave=False, file=sys.stderr):
        v, w, reached = follow_command(sim.pose, SQUARE[waypoint % len(SQUARE)], gains)
        waypoint += reached
        sim.set_command(v, w)
        sim.step()
        t = sim.time_s
        if t + 1e-9 >= next_scan:
            next_scan += 0.1
            sim.scan()
        if t + 1e-9 >= next_dirt:
            next_dirt += 0.1
            sim.read_dirt_sensor()
        if camera is not None and t + 1e-9 >= next_frame:
            next_frame += 1.0 / camera_rate_hz
            rgb, depth = sim.render()
            image_to_msg(rgb, "rgb8", s_to_stamp(t), "camera")
            image_to_msg(depth, "32FC1", s_to_stamp(t), "camera")
            frames += 1
    wall = time.perf_counter() - start
    sim.close()
    return {
        "camera": f"{camera.width}x{camera.height}" if camera else "off",
        "camera_rate_hz": camera_rate_hz if camera else 0,
        "simulated_s": sim.time_s,
        "wall_s": wall,
        "sim_s_per_wall_s": sim.time_s / wall,
        "frames": frames,
        "ms_per_frame": 1000 * wall / frames if frames else None,
        "distance_m": sim.distance_m,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per configuration")
    parser.add_argument("--camera-rate", type=float, default=30.0, help="camera frames per simulated second")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    ensure_ament_prefix()
    scenario = find_scenario("apartment")
    rows = [run(scenario, None, 0.0, args.seconds, args.seed)]
    for width, height in ((640, 480), (320, 240)):
        rows.append(run(scenario, CameraIntrinsics.from_vertical_fov(width, height, 45.6), args.camera_rate,
                        args.seconds, args.seed))
    print(f"{'camera':>10} {'rate Hz':>8} {'sim s / wall s':>15} {'ms per step+frame':>18}")
    for row in rows:
        per_frame = f"{row['ms_per_frame']:.1f}" if row["ms_per_frame"] else "-"
        print(f"{row['camera']:>10} {row['camera_rate_hz']:>8g} {row['sim_s_per_wall_s']:>15.2f} {per_frame:>18}")
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores; seed {args.seed}; {args.seconds:g} s simulated each")
    path = write_result("sim_speed", {"rows": rows, "seed": args.seed, "seconds": args.seconds, "machine": info,
                                      "versions": versions("pybullet", "numpy", "opencv-python-headless")})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

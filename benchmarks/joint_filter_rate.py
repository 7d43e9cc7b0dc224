"""Benchmark: the ch. 7 joint pose and dirt filter's update cost on one core, on the apartment and on a map four
times its size (thesis Sec. 7.2.1: the cost does not depend on the map's size; issue 15: >= 20 Hz at K = 500).

    .venv/bin/python benchmarks/joint_filter_rate.py [--particles 500] [--updates 400] [--warm-up 40] [--seed 0]
        [--out results/benchmarks/joint_filter_rate]

One update is what a replanning localiser does per dirt-sensor reading (10 Hz in the simulator; at 0.4 m/s the
robot moves 4 cm between two): JointFilter.move (the odometry motion model, then the dirt actuator Eq. 7.4 on every
particle's swept path, lazy dirt entering and collapsing cells), weigh_dirt_reading (Eq. 7.6), weigh_scan (the
likelihood field, 60 of 360 beams) and resample_if_degenerate (below 0.5 K). The inputs are localizer_rate.py's: its
route through the apartment in 0.05 m steps, its ray-cast scans, its drifting odometry. The dirt: the apartment's
0.10 m dirt grid with every cell's prior 5 specks; the reading at each step is a Poisson count of what the truth's
unit removed there (the same actuator on one amount per cell, p_clean 0.8).

The larger map: the dirt grid and the occupancy grid of the apartment tiled 2 x 2 (16 m x 12 m), the robot on the
same route in the south-west copy. Threads and CPU as localizer_rate.py (one core, pinned). Reported per map: updates
per second (median, 5th percentile) from the wall clock and from the CPU time, the held cells per update (the
per-particle state), and the ratio of the large map's median time to the apartment's.
Writes <out>/joint_filter_rate.json.
"""
from __future__ import annotations

import os

THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")
for _name in THREAD_VARIABLES:
    os.environ[_name] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from localizer_rate import (  # noqa: E402
    ALPHAS,
    INITIAL_COVARIANCE,
    MAP_RESOLUTION_M,
    RANGE,
    RESAMPLE_BELOW,
    SCAN_BEAMS,
    SCAN_MAX_M,
    odometry_along,
    ray_cast,
    route_poses,
)

OUT = Path(__file__).resolve().parents[1] / "results" / "benchmarks" / "joint_filter_rate"
TARGET_HZ = 20.0
PRIOR_SPECKS, P_CLEAN = 5.0, 0.8


def truth_counts(grid, unit, poses: np.ndarray, rng: np.random.Generator) -> list[int]:
    """The dirt sensor's count at every step: the truth's unit (the same actuator) on one amount per cell."""
    from cleanbot_dirt.sensor_paths import swept_samples
    from cleanbot_models.dirt_actuator import pass_over

    dirt = rng.poisson(PRIOR_SPECKS, grid.width * grid.height)
    specks, passed, counts = np.zeros_like(dirt), np.zeros(dirt.shape), [0]
    for a, b in zip(poses[:-1], poses[1:]):
        cells, samples = swept_samples(grid, unit, np.array([a, b]), np.zeros((1, 3)))
        removed = 0
        if len(cells):
            taken, dirt[cells], specks[cells], passed[cells] = pass_over(
                dirt[cells], specks[cells], passed[cells], np.minimum(samples[0], 16) / 16, P_CLEAN, rng)
            removed = int(taken.sum())
        counts.append(int(rng.poisson(removed)) if removed else 0)
    return counts


def run(count: int, field, dirt_grid, motion, true_poses, odometry, angles, scans, counts, warm_up, seed) -> dict:
    from cleanbot_dirt.joint_filter import DirtModel, JointFilter
    from cleanbot_dirt.particle_filter import ParticleSet

    rng = np.random.default_rng(seed)
    particles = ParticleSet.gaussian(true_poses[0], INITIAL_COVARIANCE * 0.04, count, rng)
    joint = JointFilter(particles, dirt_grid, np.full(dirt_grid.shape, PRIOR_SPECKS), DirtModel(P_CLEAN), rng)
    scan_angles = angles[0] + (angles[1] - angles[0]) * np.arange(SCAN_BEAMS)
    wall, cpu, held, errors = [], [], [], []
    for k in range(1, len(scans)):
        ranges = np.asarray(scans[k], float)
        ranges = np.where(ranges >= min(SCAN_MAX_M, RANGE["laser_max_range"]), np.inf, ranges)
        c0, t0 = time.process_time(), time.perf_counter()
        joint.move(tuple(odometry[k - 1]), tuple(odometry[k]), motion)
        joint.weigh_dirt_reading(counts[k])
        joint.weigh_scan(field.scan_log_likelihood(joint.particles.poses, ranges, scan_angles))
        joint.resample_if_degenerate(RESAMPLE_BELOW)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        held.append(len(joint.held_cells))
        mean, _ = joint.particles.mean_and_covariance()
        errors.append(float(np.hypot(*(mean[:2] - true_poses[k, :2]))))
    counted = slice(warm_up, None)
    wall, cpu = np.array(wall[counted]), np.array(cpu[counted])
    return {"particles": count, "updates": int(len(wall)),
            "rate_hz": {"median": float(1 / np.median(wall)), "p5": float(1 / np.percentile(wall, 95))},
            "cpu_rate_hz": {"median": float(1 / np.median(cpu)), "p5": float(1 / np.percentile(cpu, 95))},
            "update_ms_median": 1e3 * float(np.median(wall)), "cpu_ms_median": 1e3 * float(np.median(cpu)),
            "held_cells": {"mean": float(np.mean(held[counted])), "max": int(np.max(held[counted]))},
            "mean_position_error_m": float(np.mean(errors[counted])),
            "meets_target": bool(1 / np.median(cpu) >= TARGET_HZ)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--particles", type=int, default=500)
    parser.add_argument("--updates", type=int, default=400)
    parser.add_argument("--warm-up", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    if args.updates < 20 or args.warm_up < 1 or args.particles < 1:
        parser.error("--updates must be at least 20, --warm-up at least 1, --particles at least 1")
    from common import machine, versions

    from cleanbot_dirt.likelihood_field import OCCUPIED_AT, LikelihoodField, RangeModel
    from cleanbot_models.cleaning_unit import CleaningUnit
    from cleanbot_models.grid import GridGeometry
    from cleanbot_models.odometry_motion_model import OdometryMotionModel
    from cleanbot_models.scenario import find_scenario
    from cleanbot_sim.occupancy import occupancy_grid
    from cleanbot_tools.files import atomic_write

    cpus = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpus[0]})
    scenario = find_scenario("apartment")
    geometry, occupancy = occupancy_grid(scenario, MAP_RESOLUTION_M)
    motion = OdometryMotionModel.with_alphas(*ALPHAS)
    rng = np.random.default_rng(args.seed)
    steps = args.warm_up + args.updates + 1
    true_poses = route_poses(steps - 1)
    angles, scans = ray_cast(occupancy >= OCCUPIED_AT, geometry, true_poses, rng)
    odometry = odometry_along(true_poses, motion, rng)
    dirt_grid = GridGeometry.covering(*scenario.floor_min, *scenario.floor_max, scenario.dirt_cell_size_m)
    counts = truth_counts(dirt_grid, CleaningUnit(), true_poses, np.random.default_rng(args.seed + 1))
    rows = {}
    for scale in (1, 2):
        tiled = np.tile(occupancy, (scale, scale))
        big = GridGeometry(geometry.resolution_m, geometry.width * scale, geometry.height * scale,
                           geometry.origin_x_m, geometry.origin_y_m)
        field = LikelihoodField(tiled, big, RangeModel(**RANGE))
        grid = GridGeometry(dirt_grid.resolution_m, dirt_grid.width * scale, dirt_grid.height * scale,
                            dirt_grid.origin_x_m, dirt_grid.origin_y_m)
        name = f"{grid.width}x{grid.height} dirt cells ({grid.width * grid.resolution_m:g} x " \
               f"{grid.height * grid.resolution_m:g} m)"
        rows[name] = run(args.particles, field, grid, motion, true_poses, odometry, angles, scans, counts,
                         args.warm_up, args.seed)
    first, second = rows.values()
    ratio = second["cpu_ms_median"] / first["cpu_ms_median"]
    info = machine()
    print(f"joint filter update on 1 core ({info['cpu']}), K = {args.particles}, {args.updates} updates after "
          f"{args.warm_up}, seed {args.seed}")
    print(f"{'map':>34} {'Hz':>6} {'p5 Hz':>6} {'CPU Hz':>7} {'CPU ms':>7} {'held':>5} {'max':>4} {'err m':>6}")
    for name, row in rows.items():
        print(f"{name:>34} {row['rate_hz']['median']:>6.1f} {row['rate_hz']['p5']:>6.1f} "
              f"{row['cpu_rate_hz']['median']:>7.1f} {row['cpu_ms_median']:>7.2f} {row['held_cells']['mean']:>5.1f} "
              f"{row['held_cells']['max']:>4d} {row['mean_position_error_m']:>6.3f}")
    print(f"large map / apartment, median CPU time per update: {ratio:.2f}; >= {TARGET_HZ:g} Hz: "
          f"{all(r['meets_target'] for r in rows.values())}")
    payload = {"target_hz": TARGET_HZ, "rows": rows, "cpu_time_ratio_large_to_apartment": ratio,
               "prior_specks": PRIOR_SPECKS, "p_clean": P_CLEAN, "range_model": RANGE, "alphas": ALPHAS,
               "load_average": os.getloadavg(), "pinned_cpu": cpus[0],
               "arguments": {**vars(args), "out": str(args.out)}, "machine": info,
               "versions": versions("numpy", "scipy")}
    path = args.out / "joint_filter_rate.json"
    with atomic_write(path) as handle:
        json.dump(payload, handle, indent=2, default=float)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

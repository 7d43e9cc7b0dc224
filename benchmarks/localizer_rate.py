"""Benchmark: the Monte Carlo localiser's update rate on one core (K = 500 particles, 60 beams: >= 20 Hz?).

    .venv/bin/python benchmarks/localizer_rate.py [--particles 500 1000 2000] [--updates 500] [--warm-up 50]
        [--seed 0] [--out results/benchmarks/localizer_rate]

One filter update is what the localizer node's _on_scan does once the odometry has moved update_min_d (0.05 m) or
turned update_min_a (0.1 rad), core calls only, in its order: ParticleSet.predict (the odometry motion model,
alpha1..alpha4 of config/localizer.yaml), the scan's angles and its no-return ranges set to inf, ParticleSet.weigh
of LikelihoodField.scan_log_likelihood (60 of the 360 beams, evenly spread), resample_if_degenerate (effective
sample size below 0.5 K) and, as the node's _publish, mean_and_covariance. The node's message building (a PoseArray
of K poses, the pose and the transform) is not timed.

Map: the apartment scenario's occupancy grid at 0.05 m (cleanbot_sim.occupancy, as the simulator publishes it).
Route: a closed loop through the living room, the kitchen and the hall, driven in steps of 0.05 m (at least) and
turned on the spot in steps of 0.1 to 0.2 rad, so that every step is one update; the loop repeats until
warm-up + updates steps are there. Scans: 360 beams over 360 degrees from 0.2 to 6 m (config/sim.yaml), ray-marched
on the same grid in steps of a fifth of a cell, with 0.01 m range noise, stored as float32 like a LaserScan; no hit
within 6 m is inf. Odometry: the true motion perturbed by the same motion model (cleanbot_models'
sample_odometry_step), so the odometry drifts and the filter has to correct it. The particles start from the
node's initial covariance (0.25 m^2, 0.25 m^2, 0.07 rad^2) around the true start pose.

Threads: OMP, MKL, OpenBLAS and numba are limited to 1 thread before numpy is imported, and the process is pinned
to one CPU (sched_setaffinity), so the figures are one core's. The update path uses no numba (numpy and scipy
only); the first update, which pays any one-time cost (first calls, caches), is timed separately, and the
--warm-up updates are not counted. Reported per K: updates per second (median, 5th percentile, mean, from the
wall clock; and from the process's CPU time per update, for a shared machine), the share of each part of the
update, and the tracking error of the weighted mean against the true poses over the counted updates (a broken
filter would be fast for nothing). Writes <out>/localizer_rate.json and
<out>/localizer_rate.png.
"""
from __future__ import annotations

import os

# One core: the thread pools are sized when numpy (and numba) are first imported, so this comes before them.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")
for _name in THREAD_VARIABLES:
    os.environ[_name] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))

OUT = Path(__file__).resolve().parents[1] / "results" / "benchmarks" / "localizer_rate"
TARGET_HZ = 20.0
MAP_RESOLUTION_M = 0.05
# config/localizer.yaml
ALPHAS = (0.05, 0.01, 0.05, 0.01)
RANGE = dict(z_hit=0.95, z_rand=0.05, sigma_hit=0.2, laser_max_range=6.0, laser_likelihood_max_dist=2.0,
             max_beams=60)
UPDATE_MIN_D, UPDATE_MIN_A = 0.05, 0.1
RESAMPLE_BELOW = 0.5
INITIAL_COVARIANCE = np.diag([0.25, 0.25, 0.07])
# config/sim.yaml: scan_beams, scan_fov_deg, scan_min_range_m, scan_max_range_m, scan_noise_m
SCAN_BEAMS, SCAN_MIN_M, SCAN_MAX_M, SCAN_NOISE_M = 360, 0.2, 6.0, 0.01
# A closed loop on free floor of the apartment (config/scenarios/apartment.yaml): the living room along y = 1,
# through the south doorway (y 1.0-1.9) into the kitchen, through the kitchen-hall doorway (x 6.5-7.4) into the
# hall, back through the north doorway (y 4.0-4.9), past the table's east side and back to the start.
ROUTE = ((1.0, 1.0), (4.2, 1.0), (4.2, 1.45), (6.95, 1.45), (6.95, 4.45), (4.2, 4.45), (3.6, 2.6), (1.0, 2.6),
         (1.0, 1.0))
PARTS = ("predict", "likelihood", "weigh", "resample", "estimate")


# ---- the inputs: true poses, odometry and scans ----------------------------------------------------------------

def route_poses(count: int) -> np.ndarray:
    """count + 1 true poses (x, y, yaw) along the loop, each one update step from the last: a drive of
    update_min_d (a leg's length split evenly, so at least 0.05 m) or a turn on the spot of at least update_min_a
    (a corner's turn split evenly into steps of 0.1 to 0.2 rad)."""
    poses = [(ROUTE[0][0], ROUTE[0][1], 0.0)]
    while len(poses) <= count:
        for (x0, y0), (x1, y1) in zip(ROUTE[:-1], ROUTE[1:]):
            heading = math.atan2(y1 - y0, x1 - x0)
            x, y, yaw = poses[-1]
            turn = math.remainder(heading - yaw, math.tau)
            if abs(turn) > 1e-9:
                steps = max(1, int(abs(turn) / UPDATE_MIN_A + 1e-9))
                poses += [(x, y, math.remainder(yaw + turn * k / steps, math.tau)) for k in range(1, steps + 1)]
            length = math.hypot(x1 - x0, y1 - y0)
            steps = max(1, int(length / UPDATE_MIN_D + 1e-9))
            poses += [(x0 + (x1 - x0) * k / steps, y0 + (y1 - y0) * k / steps, heading) for k in range(1, steps + 1)]
    return np.array(poses[:count + 1])


def ray_cast(occupied: np.ndarray, geometry, poses: np.ndarray, rng: np.random.Generator) -> tuple:
    """360-beam scans (float32 ranges, inf where nothing is hit within the range) from every pose: each ray is
    marched from the minimum range in steps of a fifth of a cell until it enters an occupied cell."""
    angles = -math.pi + (2 * math.pi / SCAN_BEAMS) * np.arange(SCAN_BEAMS)   # cleanbot_sim.laser.ScanGeometry
    step = geometry.resolution_m / 5
    distances = np.arange(SCAN_MIN_M, SCAN_MAX_M + step / 2, step)
    scans = np.empty((len(poses), SCAN_BEAMS), np.float32)
    for k, (x, y, yaw) in enumerate(poses):
        directions = yaw + angles
        px = x + distances[None, :] * np.cos(directions)[:, None]
        py = y + distances[None, :] * np.sin(directions)[:, None]
        rows, cols = geometry.cell_of(px, py)
        inside = geometry.contains(rows, cols)
        hit = np.ones(px.shape, bool)   # leaving the map counts as a hit (the outer walls are inside it anyway)
        hit[inside] = occupied[rows[inside], cols[inside]]
        first = np.argmax(hit, axis=1)
        ranges = np.where(hit.any(axis=1), distances[first], np.inf)
        ranges = ranges + rng.normal(0.0, SCAN_NOISE_M, ranges.shape)
        ranges = np.where(np.isfinite(ranges), np.maximum(ranges, SCAN_MIN_M), np.inf)
        ranges[ranges >= SCAN_MAX_M] = np.inf
        scans[k] = ranges
    return angles, scans


def odometry_along(true_poses: np.ndarray, model, rng: np.random.Generator) -> np.ndarray:
    """The odometry's poses: the true motion of every step perturbed by the motion model (as the simulator's)."""
    from cleanbot_models.odometry_motion_model import sample_odometry_step

    odometry = [tuple(true_poses[0])]
    for before, after in zip(true_poses[:-1], true_poses[1:]):
        odometry.append(sample_odometry_step(odometry[-1], before, after, model, rng))
    return np.array(odometry)


# ---- the filter -------------------------------------------------------------------------------------------------

def run_filter(count: int, field, motion, true_poses, odometry, angles, scans, warm_up: int, seed: int) -> dict:
    """One filter over the route, the node's sequence of core calls per update, each part timed."""
    from cleanbot_dirt.particle_filter import ParticleSet
    from cleanbot_models.planar import wrap_angles

    rng = np.random.default_rng(seed)
    particles = ParticleSet.gaussian(true_poses[0], INITIAL_COVARIANCE, count, rng)
    offset = (0.0, 0.0, 0.0)               # the simulator's laser sits above the base's origin
    angle_min, angle_increment = float(angles[0]), float(angles[1] - angles[0])
    max_range = min(SCAN_MAX_M, RANGE["laser_max_range"])
    times = np.zeros((len(scans), len(PARTS)))
    estimates = np.zeros((len(scans), 3))
    resampled = np.zeros(len(scans), bool)
    last_odom = None
    cpu = np.zeros(len(scans))
    clock = time.perf_counter
    for k in range(len(scans)):
        odom = tuple(odometry[k])
        c0 = time.process_time()
        t0 = clock()
        if last_odom is not None:
            particles.predict(last_odom, odom, motion, rng)
        t1 = clock()
        scan_angles = angle_min + angle_increment * np.arange(len(scans[k]))
        ranges = np.asarray(scans[k], float)
        ranges = np.where(ranges >= max_range, np.inf, ranges)
        log_likelihoods = field.scan_log_likelihood(particles.poses, ranges, scan_angles, offset)
        t2 = clock()
        particles.weigh(log_likelihoods)
        t3 = clock()
        resampled[k] = particles.resample_if_degenerate(rng, RESAMPLE_BELOW)
        t4 = clock()
        mean, _ = particles.mean_and_covariance()
        t5 = clock()
        cpu[k] = time.process_time() - c0
        last_odom = odom
        times[k] = (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)
        estimates[k] = mean
    counted = slice(warm_up, None)
    total = times[counted].sum(axis=1)
    rate = 1.0 / total
    position_error = np.hypot(*(estimates[counted, :2] - true_poses[counted, :2]).T)
    yaw_error = np.abs(wrap_angles(estimates[counted, 2] - true_poses[counted, 2]))
    odometry_error = np.hypot(*(odometry[counted, :2] - true_poses[counted, :2]).T)
    shares = times[counted].sum(axis=0) / times[counted].sum()
    return {
        "particles": count, "updates": int(len(total)), "warm_up_updates": warm_up,
        "first_update_s": float(times[0].sum()),
        "rate_hz": {"median": float(np.median(rate)), "p5": float(np.percentile(rate, 5)),
                    "mean": float(len(total) / total.sum())},
        "update_ms": {"median": 1e3 * float(np.median(total)), "p95": 1e3 * float(np.percentile(total, 95)),
                      "max": 1e3 * float(total.max())},
        # The process's CPU time per update: what the update costs one core when the machine is shared.
        "cpu_rate_hz": {"median": float(1.0 / np.median(cpu[counted])),
                        "p5": float(1.0 / np.percentile(cpu[counted], 95)),
                        "mean": float(len(total) / cpu[counted].sum())},
        "share": {part: float(s) for part, s in zip(PARTS, shares)},
        "part_ms_median": {part: 1e3 * float(np.median(times[counted, j])) for j, part in enumerate(PARTS)},
        "resampled_share": float(resampled[counted].mean()),
        "tracking": {"mean_position_error_m": float(position_error.mean()),
                     "p95_position_error_m": float(np.percentile(position_error, 95)),
                     "max_position_error_m": float(position_error.max()),
                     "mean_yaw_error_rad": float(yaw_error.mean()),
                     "odometry_mean_position_error_m": float(odometry_error.mean()),
                     "odometry_final_position_error_m": float(odometry_error[-1])},
        "meets_target": bool(np.median(rate) >= TARGET_HZ),
    }


def plot(path: Path, rows: list[dict], title: str) -> Path:
    from matplotlib.figure import Figure

    from cleanbot_tools.files import save_figure_png

    figure = Figure(figsize=(8.4, 3.4))
    rate_axes, share_axes = figure.subplots(1, 2)
    ks = [row["particles"] for row in rows]
    rate_axes.plot(ks, [row["rate_hz"]["median"] for row in rows], "o-", label="median")
    rate_axes.plot(ks, [row["rate_hz"]["p5"] for row in rows], "s--", label="5th percentile")
    rate_axes.axhline(TARGET_HZ, color="black", linewidth=0.8, linestyle=":", label=f"{TARGET_HZ:g} Hz target")
    rate_axes.set_xscale("log")
    rate_axes.set_xticks(ks, [str(k) for k in ks])
    rate_axes.minorticks_off()
    rate_axes.set_xlabel("particles K")
    rate_axes.set_ylabel("filter updates per second (1 core)")
    rate_axes.set_ylim(bottom=0)
    rate_axes.grid(True, linewidth=0.3)
    rate_axes.legend(fontsize="x-small")
    bottom = np.zeros(len(rows))
    for part in PARTS:
        values = np.array([row["share"][part] for row in rows]) * 100
        share_axes.bar([str(k) for k in ks], values, bottom=bottom, label=part)
        bottom += values
    share_axes.set_xlabel("particles K")
    share_axes.set_ylabel("share of the update time (%)")
    share_axes.legend(fontsize="x-small", loc="lower right")
    figure.suptitle(title, fontsize="small")
    figure.tight_layout()
    return save_figure_png(figure, path, 110)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--particles", type=int, nargs="+", default=[500, 1000, 2000])
    parser.add_argument("--updates", type=int, default=500, help="filter updates counted per K")
    parser.add_argument("--warm-up", type=int, default=50, help="filter updates before the counted ones")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    if args.updates < 20 or args.warm_up < 1 or min(args.particles) < 1:
        parser.error("--updates must be at least 20, --warm-up at least 1, every K at least 1")
    from common import machine, versions
    from tqdm import tqdm

    from cleanbot_dirt.likelihood_field import OCCUPIED_AT, LikelihoodField, RangeModel
    from cleanbot_models.odometry_motion_model import OdometryMotionModel
    from cleanbot_models.scenario import find_scenario
    from cleanbot_sim.occupancy import occupancy_grid
    from cleanbot_tools.files import atomic_write

    cpus = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpus[0]})
    scenario = find_scenario("apartment")
    geometry, occupancy = occupancy_grid(scenario, MAP_RESOLUTION_M)
    model = RangeModel(**RANGE)
    field = LikelihoodField(occupancy, geometry, model)
    motion = OdometryMotionModel.with_alphas(*ALPHAS)
    steps = args.warm_up + args.updates
    rng = np.random.default_rng(args.seed)
    true_poses = route_poses(steps - 1)
    assert len(true_poses) == steps
    begin = time.perf_counter()
    angles, scans = ray_cast(occupancy >= OCCUPIED_AT, geometry, true_poses, rng)
    ray_cast_s = time.perf_counter() - begin
    odometry = odometry_along(true_poses, motion, rng)
    valid = np.isfinite(scans[:, field.beam_subset(SCAN_BEAMS)]).sum(axis=1)

    rows = []
    for count in tqdm(args.particles, desc="particle counts", file=sys.stderr):
        rows.append(run_filter(count, field, motion, true_poses, odometry, angles, scans, args.warm_up, args.seed))

    info = machine()
    print(f"\nlocaliser update on 1 core (CPU {cpus[0]} of {len(cpus)}, {info['cpu']}), apartment map "
          f"{geometry.width}x{geometry.height} at {geometry.resolution_m:g} m, {SCAN_BEAMS} beams -> "
          f"{model.max_beams} used ({valid.mean():.1f} with a return on average), {args.updates} updates after "
          f"{args.warm_up} warm-up, seed {args.seed}")
    print(f"{'K':>5} {'median Hz':>9} {'p5 Hz':>7} {'mean Hz':>7} {'CPU Hz':>6} {'median ms':>9} {'first ms':>8}  "
          f"{'predict':>7} {'likeli.':>7} {'weigh':>6} {'resamp.':>7} {'estim.':>6}  {'resampled':>9} "
          f"{'err m':>6} {'p95 m':>6} {'yaw rad':>7} {'odom m':>6} {'>=20 Hz':>7}")
    for row in rows:
        share = row["share"]
        tracking = row["tracking"]
        print(f"{row['particles']:>5} {row['rate_hz']['median']:>9.1f} {row['rate_hz']['p5']:>7.1f} "
              f"{row['rate_hz']['mean']:>7.1f} {row['cpu_rate_hz']['median']:>6.1f} "
              f"{row['update_ms']['median']:>9.2f} {1e3 * row['first_update_s']:>8.2f}  "
              + " ".join(f"{100 * share[p]:>6.1f}%" for p in PARTS)
              + f"  {100 * row['resampled_share']:>8.1f}% {tracking['mean_position_error_m']:>6.3f} "
              f"{tracking['p95_position_error_m']:>6.3f} {tracking['mean_yaw_error_rad']:>7.3f} "
              f"{tracking['odometry_mean_position_error_m']:>6.3f} {'yes' if row['meets_target'] else 'NO':>7}")
    route_m = float(np.hypot(*np.diff(true_poses[:, :2], axis=0).T).sum())
    payload = {
        "target_hz": TARGET_HZ, "rows": rows,
        "meets_target_at_500": next((row["meets_target"] for row in rows if row["particles"] == 500), None),
        "setup": {"map": f"apartment occupancy grid {geometry.width}x{geometry.height} at "
                         f"{geometry.resolution_m:g} m (cleanbot_sim.occupancy)",
                  "route": [list(p) for p in ROUTE], "route_length_m": route_m, "steps": steps,
                  "update_min_d_m": UPDATE_MIN_D, "update_min_a_rad": UPDATE_MIN_A,
                  "scan": {"beams": SCAN_BEAMS, "min_range_m": SCAN_MIN_M, "max_range_m": SCAN_MAX_M,
                           "noise_m": SCAN_NOISE_M, "ray_march_step_m": geometry.resolution_m / 5,
                           "mean_used_beams_with_return": float(valid.mean())},
                  "range_model": RANGE, "alphas": ALPHAS, "resample_below": RESAMPLE_BELOW,
                  "initial_covariance_diag": np.diag(INITIAL_COVARIANCE).tolist(),
                  "timed_sequence": "predict; angles and no-return ranges; weigh(scan_log_likelihood); "
                                    "resample_if_degenerate; mean_and_covariance (the node's _on_scan and _publish, "
                                    "core calls only; message building not timed)",
                  "numba": "not on the update path (numpy/scipy only); first update timed separately"},
        "threads": {name: os.environ[name] for name in THREAD_VARIABLES},
        "pinned_cpu": cpus[0], "cpus_allowed_before_pinning": len(cpus), "ray_cast_s": ray_cast_s,
        "load_average": os.getloadavg(), "arguments": {**vars(args), "out": str(args.out)}, "machine": info,
        "versions": versions("numpy", "scipy"),
    }
    path = args.out / "localizer_rate.json"
    with atomic_write(path) as handle:
        json.dump(payload, handle, indent=2, default=float)
    figure = plot(args.out / "localizer_rate.png", rows,
                  f"MCL update, 60 of 360 beams, apartment 0.05 m map, 1 core ({info['cpu']}); "
                  f"{args.updates} updates, seed {args.seed}")
    print(f"wrote {path}\nwrote {figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

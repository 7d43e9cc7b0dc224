"""Benchmark: what the coverage planner's goal limits bound, and how soon a stop request ends a plan (issue 13).

    PYTHONPATH=src/cleanbot_coverage:src/cleanbot_models:src/cleanbot_sim:src/cleanbot_tools \
        .venv/bin/python benchmarks/coverage_limits.py [--spacings 0.01 0.005 0.0035] [--stops 6] [--seed 0]

1. Cloud size: the toy car sampled at each spacing (denser = more points), the time of its surface patches (Sec.
   4.1.1, the stage that grows fastest with the points) and of a whole Curvature-GTSP plan: what max_cloud_points
   bounds.
2. IK samples: the Curvature-GTSP at 3, 100 and 1000 samples per patch, and the Joint-GTSP's largest component
   (its node count and the time of its all-pairs step) at 3, 10 and 20: what max_ik_samples and max_gtsp_nodes bound.
3. Stop latency: plans of the Joint-GTSP (20 samples) and of the Curvature-GTSP (1000 samples) asked to stop at
   --stops evenly spread moments; the seconds from the request to the plan's end (PlanInterrupted), and the stage.
Prints tables and writes results/benchmarks/coverage_limits.json.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import machine, versions, write_result  # noqa: E402

import cleanbot_coverage.coverage_plan as coverage_plan  # noqa: E402
from cleanbot_coverage.coverage_plan import PlannerOptions, arm_for_scenario, plan_coverage  # noqa: E402
from cleanbot_coverage.interruption import PlanInterrupted, interruptible  # noqa: E402
from cleanbot_coverage.surface_patches import surface_patches  # noqa: E402
from cleanbot_models.scenario import DEFAULT_PR2_SCENARIO, find_scenario  # noqa: E402
from cleanbot_sim.object_scanner import sample_object_cloud  # noqa: E402


def cloud_rows(scenario, viewpoint, spacings, seed: int) -> list[dict]:
    rows = []
    for spacing in spacings:
        cloud = sample_object_cloud(scenario, "toy_car", viewpoint, spacing)
        started = time.perf_counter()
        surface_patches(cloud, viewpoint, rng=np.random.default_rng(seed))
        patches_s = time.perf_counter() - started
        started = time.perf_counter()
        plan_coverage(cloud, PlannerOptions(method="curvature_gtsp", seed=seed), scenario)
        rows.append({"spacing_m": spacing, "points": len(cloud), "patches_s": patches_s,
                     "plan_s": time.perf_counter() - started})
        print(f"  {spacing:7.4f} m {len(cloud):7d} points: patches {patches_s:6.1f} s, whole plan "
              f"{rows[-1]['plan_s']:6.1f} s", flush=True)
    return rows


def sample_rows(scenario, cloud, seed: int) -> list[dict]:
    rows = []
    all_pairs = coverage_plan._all_pairs
    for method, counts in (("curvature_gtsp", (3, 100, 1000)), ("joint_gtsp", (3, 10, 20))):
        for count in counts:
            steps = []

            def timed(rows_, cols, weights, size, _steps=steps):
                started = time.perf_counter()
                result = all_pairs(rows_, cols, weights, size)
                _steps.append((size, time.perf_counter() - started))
                return result

            coverage_plan._all_pairs = timed   # measure the Joint-GTSP's step where it is called
            try:
                started = time.perf_counter()
                plan_coverage(cloud, PlannerOptions(method=method, ik_samples=count, seed=seed), scenario)
                plan_s = time.perf_counter() - started
            finally:
                coverage_plan._all_pairs = all_pairs
            nodes, step_s = max(steps) if steps and method == "joint_gtsp" else (0, 0.0)
            rows.append({"method": method, "ik_samples": count, "plan_s": plan_s,
                         "largest_gtsp_nodes": nodes, "largest_all_pairs_s": step_s})
            print(f"  {method:15} {count:5d} samples: plan {plan_s:6.1f} s" +
                  (f", largest component's Joint-GTSP {nodes} nodes, all-pairs {step_s:.1f} s" if nodes else ""),
                  flush=True)
    return rows


def stopped_plan(cloud, options: PlannerOptions, scenario, after_s: float) -> tuple[str, float] | None:
    """A plan asked to stop after_s seconds in: (the stage it was in, seconds from the request to its end), or None
    when it finished first."""
    stage = ["-"]
    began = time.perf_counter()
    try:
        with interruptible(lambda: time.perf_counter() - began > after_s):
            plan_coverage(cloud, options, scenario, progress=lambda s, _f: stage.__setitem__(0, s))
    except PlanInterrupted:
        return stage[0], time.perf_counter() - began - after_s
    return None


def stop_rows(scenario, cloud, stops: int, seed: int) -> list[dict]:
    rows = []
    for method, count in (("joint_gtsp", 20), ("curvature_gtsp", 1000)):
        options = PlannerOptions(method=method, ik_samples=count, seed=seed)
        started = time.perf_counter()
        plan_coverage(cloud, options, scenario)
        whole_s = time.perf_counter() - started
        for k in range(stops):
            after_s = whole_s * (k + 0.5) / stops
            row = {"method": method, "ik_samples": count, "stop_at_s": after_s, "whole_plan_s": whole_s}
            stopped = stopped_plan(cloud, options, scenario, after_s)
            if stopped is None:
                rows.append({**row, "finished": True})
                continue
            stage, latency = stopped
            rows.append({**row, "stage": stage, "latency_s": latency, "finished": False})
            print(f"  {method:15} {count:5d} samples, stop at {after_s:5.1f} s of {whole_s:5.1f} s in "
                  f"{stage:18}: ended {latency:.3f} s later", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--spacings", type=float, nargs="+", default=[0.01, 0.005, 0.0035])
    parser.add_argument("--stops", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    scenario = find_scenario(DEFAULT_PR2_SCENARIO)
    arm = arm_for_scenario(scenario)
    viewpoint = arm.head_camera_position(scenario.pr2.head_pan_tilt)
    cloud = sample_object_cloud(scenario, "toy_car", viewpoint, 0.01)
    plan_coverage(cloud, PlannerOptions(method="joint_gtsp", ik_samples=1), scenario)   # numba compiled first
    print("1. cloud size (toy car):")
    clouds = cloud_rows(scenario, viewpoint, args.spacings, args.seed)
    print("2. IK samples (toy car, 1 cm spacing):")
    samples = sample_rows(scenario, cloud, args.seed)
    print("3. stop latency:")
    stops = stop_rows(scenario, cloud, args.stops, args.seed)
    latencies = [r["latency_s"] for r in stops if not r["finished"]]
    print(f"   worst {max(latencies):.3f} s, median {np.median(latencies):.3f} s over {len(latencies)} stops")
    path = write_result("coverage_limits", {"clouds": clouds, "ik_samples": samples, "stops": stops,
                                            "seed": args.seed, "machine": machine(),
                                            "versions": versions("numpy", "scipy", "numba")})
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()

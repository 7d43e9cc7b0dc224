"""Benchmark: the structure of the thesis's Tables 4.1 (chair) and 4.2 (toy car) on the simulator's two objects.

    PYTHONPATH=src/cleanbot_coverage:src/cleanbot_models:src/cleanbot_sim:src/cleanbot_tools \
        .venv/bin/python benchmarks/coverage_tables.py [--repetitions 10] [--objects chair toy_car] [--quick]

Every object's cloud is the simulated PR2 head camera's view of it (cleanbot_sim.object_scanner, 1 cm spacing, no
noise), taken once. For every object and seeded repetition the surface patches and Euclidean graph are built once
(the seed changes the set cover's tie-breaking and the IK restarts), then for the thesis's sample counts (chair 1,
3, 100; toy car 1, 9, 100; sampled once per seed and count, the sampling time counted in every method's calculation
time) and both cost functions (Eq. 4.2 effort, Eq. 4.3 task time) the Euclidean TSP, the Curvature-GTSP and the
Joint-GTSP plan every component of the reachable patches, and the motion is built and checked; so does this
implementation's hierarchical Joint-GTSP (its poses from the Joint-GTSP over 1 sample, its joints from the Fig. 4.5
step over the row's samples), a fourth column without thesis figures. The Joint-GTSP runs only up to
--joint-max-samples (default 9): with 100 samples its graph has 100 nodes per edge end (about 100 000 on the chair),
beyond the all-pairs completion and the solver here, as it was in the thesis.

Printed per object, cost function and sample count, mean +- std over the seeds: the thesis's figures (Euclidean
distance, task time or effort of the solver's paths over the surface, the same patches for every method;
calculation time, i.e. solving given the Euclidean graph: IK samples, costs, solver, layered shortest path), then
what this implementation adds (the executed motion's task time or effort with its dense legs and transfers, the
motion building time, the planned and reachable patches, the colliding sponge poses), the thesis's calculation
time for the row and the ratio thesis / ours. Writes results/benchmarks/coverage_tables.json.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).parent))
from common import machine, versions, write_result  # noqa: E402

from cleanbot_coverage.coverage_plan import (  # noqa: E402
    METHODS,
    PlannerOptions,
    arm_for_scenario,
    cloud_graph,
    plan_on_graph,
)
from cleanbot_coverage.euclidean_graph import patch_ik_samples  # noqa: E402
from cleanbot_coverage.joint_costs import COST_FUNCTIONS, DEFAULT_BETA  # noqa: E402
from cleanbot_models.scenario import DEFAULT_PR2_SCENARIO, find_scenario  # noqa: E402
from cleanbot_sim.object_scanner import sample_object_cloud  # noqa: E402

# Calculation times [s] of Tables 4.1/4.2: THESIS_CALC_S[object][cost function][method] = (1 sample, max samples,
# 100 samples); None where the thesis has no result (Joint-GTSP with 100 samples).
THESIS_CALC_S = {
    "chair": {"task_time": {"euclidean_tsp": (3.84, 3.73, 23.92), "curvature_gtsp": (114.40, 129.60, 148.42),
                            "joint_gtsp": (118.03, 1649.11, None)},
              "effort": {"euclidean_tsp": (4.12, 4.19, 12.01), "curvature_gtsp": (133.27, 137.88, 152.72),
                         "joint_gtsp": (131.06, 1808.60, None)}},
    "toy_car": {"task_time": {"euclidean_tsp": (1.06, 1.15, 4.29), "curvature_gtsp": (30.01, 30.84, 35.25),
                              "joint_gtsp": (31.07, 1549.44, None)},
                "effort": {"euclidean_tsp": (1.11, 1.17, 2.47), "curvature_gtsp": (32.16, 31.98, 33.50),
                           "joint_gtsp": (26.58, 2255.48, None)}},
}
THESIS_SAMPLES = {"chair": (1, 3, 100), "toy_car": (1, 9, 100)}
# The thesis's column order, then this implementation's addition (no thesis figures).
TABLE_ORDER = ("euclidean_tsp", "curvature_gtsp", "joint_gtsp", "hierarchical_joint_gtsp")
SHORT = {"euclidean_tsp": "TSP", "curvature_gtsp": "Curvature-GTSP", "joint_gtsp": "Joint-GTSP",
         "hierarchical_joint_gtsp": "Hier. Joint-GTSP"}


def thesis_calc_s(name: str, cost_function: str, method: str, samples: int) -> tuple[float | None, int | None]:
    row = {1: 0, 100: 2}.get(samples, 1)
    thesis = THESIS_CALC_S[name][cost_function].get(method)
    return (None, None) if thesis is None else (thesis[row], THESIS_SAMPLES[name][row])


def run_object(scenario, arm, name: str, repetitions: int, sample_counts, joint_max: int, beta: float,
               bar) -> list:
    runs = []
    cloud = sample_object_cloud(scenario, name, arm.head_camera_position(scenario.pr2.head_pan_tilt))
    for seed in range(repetitions):
        graph, scene = cloud_graph(cloud, scenario, arm, seed)
        for samples in sample_counts:
            started = time.perf_counter()
            patch_samples = patch_ik_samples(graph, arm, samples, np.random.default_rng(seed),
                                             np.concatenate(graph.components))
            sampling_s = time.perf_counter() - started
            found = float(np.mean([len(s) for s in patch_samples.values()]))
            for cost_function in COST_FUNCTIONS:
                for method in METHODS:
                    bar.set_description(f"{name} seed {seed} m={samples} {cost_function} {method}")
                    if method == "joint_gtsp" and samples > joint_max:
                        bar.update()
                        continue
                    options = PlannerOptions(method=method, cost_function=cost_function, ik_samples=samples,
                                             seed=seed, beta=beta)
                    plan = plan_on_graph(graph, arm, options, scene=scene, home_configuration=scenario.pr2.arm_start,
                                         patch_samples=patch_samples, sampling_time_s=sampling_s)
                    runs.append({"object": name, "seed": seed, "samples": samples, "mean_samples_found": found,
                                 "cost_function": cost_function, "method": method, "path_poses": len(plan.patch_order),
                                 **vars(plan.figures)})
                    bar.update()
    return runs


def summarise(runs: list, name: str, samples: int, cost_function: str) -> list[dict]:
    rows = []
    for method in TABLE_ORDER:
        chosen = [r for r in runs if (r["object"], r["samples"], r["cost_function"], r["method"])
                  == (name, samples, cost_function, method)]
        if not chosen:
            continue
        row = {"method": method, "count": len(chosen)}
        for key in ("euclidean_distance_m", "surface_distance_m", "task_time_s", "effort_rad", "surface_task_time_s",
                    "surface_effort_rad", "calculation_time_s", "motion_time_s", "patch_count",
                    "reachable_patch_count", "planned_patch_count", "mean_samples_found", "colliding_pose_count",
                    "arm_colliding_pose_count"):
            values = np.array([r[key] for r in chosen], float)
            row[key] = (float(values.mean()), float(values.std()))
        row["thesis_calc_s"], row["thesis_samples"] = thesis_calc_s(name, cost_function, method, samples)
        rows.append(row)
    return rows


def print_table(name: str, samples: int, cost_function: str, rows: list[dict]) -> None:
    if not rows:
        return
    first = rows[0]
    print(f"\n{name}, {cost_function}, {samples} IK samples (found {first['mean_samples_found'][0]:.1f}/patch); "
          f"patches {first['patch_count'][0]:.0f}, reachable {first['reachable_patch_count'][0]:.0f} "
          f"(means over {first['count']} seeds)")
    if cost_function == "task_time":
        surface, executed = ("surface_task_time_s", "Task Time [s]"), ("task_time_s", "  executed [s]")
    else:
        surface, executed = ("surface_effort_rad", "Manip. Effort"), ("effort_rad", "  executed")
    print(f"  {'':22}" + "".join(f"{SHORT[r['method']]:>22}" for r in rows))
    for key, label in (("surface_distance_m", "Eucl. Distance [m]"), surface, ("calculation_time_s", "Calc. Time [s]"),
                       executed, ("motion_time_s", "  motion built [s]"), ("planned_patch_count", "  patches executed"),
                       ("colliding_pose_count", "  sponge collisions"),
                       ("arm_colliding_pose_count", "  arm link collisions")):
        print(f"  {label:22}" + "".join(f"{r[key][0]:13.2f} ± {r[key][1]:6.2f}" for r in rows))
    print(f"  {'thesis Calc. [s]':22}" + "".join(
        f"{'—':>22}" if r["thesis_calc_s"] is None else f"{r['thesis_calc_s']:12.2f} ({r['thesis_samples']:3d} smp)"
        for r in rows))
    print(f"  {'thesis / ours':22}" + "".join(
        f"{'—':>22}" if r["thesis_calc_s"] is None else f"{r['thesis_calc_s'] / r['calculation_time_s'][0]:21.1f}x"
        for r in rows))


def print_hundred_against_joint(runs: list, name: str, cost_function: str, joint_samples: int) -> None:
    """The thesis's last claim of Sec. 4.4: with 100 samples the hierarchical planner beats the Joint-GTSP at its
    largest sample count. Per seed (same graph), for the Curvature-GTSP and the hierarchical Joint-GTSP."""
    key = "surface_task_time_s" if cost_function == "task_time" else "surface_effort_rad"

    def by_seed(method, samples):
        return {r["seed"]: r[key] for r in runs if (r["object"], r["cost_function"], r["method"], r["samples"])
                == (name, cost_function, method, samples)}
    joint = by_seed("joint_gtsp", joint_samples)
    for method in ("curvature_gtsp", "hierarchical_joint_gtsp"):
        ours = by_seed(method, 100)
        seeds = sorted(set(joint) & set(ours))
        if not seeds:
            continue
        difference = np.array([ours[s] - joint[s] for s in seeds])
        relative = np.array([ours[s] / joint[s] - 1 for s in seeds])
        print(f"  {SHORT[method]}(100) - Joint-GTSP({joint_samples}), {name} {cost_function}: "
              f"{difference.mean():+.2f} ± {difference.std():.2f} ({100 * relative.mean():+.1f} %), "
              f"lower on {int((difference < 0).sum())} of {len(seeds)} seeds")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repetitions", type=int, default=10)
    parser.add_argument("--objects", nargs="+", default=["chair", "toy_car"], choices=["chair", "toy_car"])
    parser.add_argument("--samples", type=int, nargs="+", default=None,
                        help="IK samples per pose (default: the thesis's, chair 1 3 100, toy car 1 9 100)")
    parser.add_argument("--joint-max-samples", type=int, default=9, help="largest sample count for the Joint-GTSP")
    parser.add_argument("--beta", type=float, default=DEFAULT_BETA,
                        help="Curvature-GTSP weight of rotation against distance in metres (Eq. 4.6; thesis 0.9)")
    parser.add_argument("--quick", action="store_true", help="one repetition with 1 and 3 samples (development)")
    args = parser.parse_args()
    if args.quick:
        args.repetitions, args.samples = 1, [1, 3]
    sample_counts = {name: args.samples or list(THESIS_SAMPLES[name]) for name in args.objects}
    scenario = find_scenario(DEFAULT_PR2_SCENARIO)
    arm = arm_for_scenario(scenario)
    total = sum(args.repetitions * len(sample_counts[name]) * len(COST_FUNCTIONS) * len(METHODS)
                for name in args.objects)
    runs = []
    with tqdm(total=total, file=sys.stderr) as bar:
        for name in args.objects:
            runs += run_object(scenario, arm, name, args.repetitions, sample_counts[name],
                               args.joint_max_samples, args.beta, bar)
    tables = {}
    for name in args.objects:
        for cost_function in ("task_time", "effort"):
            for samples in sample_counts[name]:
                rows = summarise(runs, name, samples, cost_function)
                tables[f"{name}/{cost_function}/{samples}"] = rows
                print_table(name, samples, cost_function, rows)
    print("\nWith 100 IK samples against the Joint-GTSP at its largest sample count (paired by seed):")
    for name in args.objects:
        few = [m for m in sample_counts[name] if 1 < m <= args.joint_max_samples]
        if 100 in sample_counts[name] and few:
            for cost_function in ("task_time", "effort"):
                print_hundred_against_joint(runs, name, cost_function, max(few))
    path = write_result("coverage_tables", {"tables": tables, "runs": runs, "arguments": vars(args),
                                            "machine": machine(),
                                            "versions": versions("numpy", "scipy", "pin", "coal", "elkai", "numba")})
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()

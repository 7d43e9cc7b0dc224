"""Benchmark: the structure of the thesis's Tables 4.1 (chair) and 4.2 (toy car) on the simulator's two objects.

    PYTHONPATH=src/cleanbot_coverage:src/cleanbot_models:src/cleanbot_sim:src/cleanbot_tools \
        .venv/bin/python benchmarks/coverage_tables.py [--repetitions 10] [--objects chair toy_car] [--quick] \
        [--radius 0.10] [--neighbours 8] [--out coverage_tables]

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
distance, task time (Eq. 4.3 at the thesis's omega = 2 rad/s for every joint; at the URDF limits beside it) or
effort of the solver's paths over the surface, the same patches for every method; calculation time, i.e. solving
given the Euclidean graph: IK samples, costs, solver, layered shortest path), the angle between the sponge's heading
and its move to the next row (0 when the sponge travels where it points, issue 16), then what this implementation
adds (the executed motion's task time or effort with its dense legs and transfers, the motion building time, the
planned and reachable patches, the colliding sponge poses), the thesis's calculation time for the row and the
ratio thesis / ours. Then every cell as a ratio to the Joint-GTSP(1) of the same seed beside the thesis's ratio
(our objects, arm and units differ; the ratios carry over), the claims of Sec. 4.4's text judged on the paired
seeds (t-test p-values), and the paired test of the last claim (100 samples against the Joint-GTSP's largest
count). --radius / --neighbours change the graph's neighbourhood (issue 16, item 6: the toy car's components).
Writes results/benchmarks/<--out, default coverage_tables>.json. --summarise a.json b.json prints and writes the
same from the runs of earlier results, e.g. the chair and the toy car run side by side (--objects chair --out
coverage_tables_chair, and the same for toy_car).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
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
    heading_travel_angles_deg,
    plan_on_graph,
)
from cleanbot_coverage.euclidean_graph import GraphParameters, patch_ik_samples  # noqa: E402
from cleanbot_coverage.joint_costs import COST_FUNCTIONS, DEFAULT_BETA  # noqa: E402
from cleanbot_models.scenario import DEFAULT_PR2_SCENARIO, find_scenario  # noqa: E402
from cleanbot_sim.object_scanner import sample_object_cloud  # noqa: E402
from cleanbot_tools.files import atomic_write  # noqa: E402

# Tables 4.1/4.2: THESIS_TABLES[object][cost function][samples][method] = (Eucl. distance m, task time s or effort,
# calc. time s), means over the thesis's 10 runs; no Joint-GTSP row with 100 samples (the thesis had none).
THESIS_TABLES = {
    "chair": {
        "task_time": {1: {"euclidean_tsp": (9.54, 153.46, 3.84), "curvature_gtsp": (12.03, 97.76, 114.40),
                          "joint_gtsp": (12.26, 94.58, 118.03)},
                      3: {"euclidean_tsp": (9.54, 138.34, 3.73), "curvature_gtsp": (12.04, 87.15, 129.60),
                          "joint_gtsp": (13.03, 84.53, 1649.11)},
                      100: {"euclidean_tsp": (9.54, 101.60, 23.92), "curvature_gtsp": (12.09, 69.91, 148.42)}},
        "effort": {1: {"euclidean_tsp": (9.54, 335.88, 4.12), "curvature_gtsp": (12.11, 228.70, 133.27),
                       "joint_gtsp": (12.09, 215.65, 131.06)},
                   3: {"euclidean_tsp": (9.54, 305.39, 4.19), "curvature_gtsp": (12.19, 204.59, 137.88),
                       "joint_gtsp": (13.10, 183.73, 1808.60)},
                   100: {"euclidean_tsp": (9.54, 206.81, 12.01), "curvature_gtsp": (12.18, 134.49, 152.72)}}},
    "toy_car": {
        "task_time": {1: {"euclidean_tsp": (5.89, 85.00, 1.06), "curvature_gtsp": (7.61, 72.08, 30.01),
                          "joint_gtsp": (7.48, 63.31, 31.07)},
                      9: {"euclidean_tsp": (5.89, 72.25, 1.15), "curvature_gtsp": (7.88, 61.60, 30.84),
                          "joint_gtsp": (8.49, 60.85, 1549.44)},
                      100: {"euclidean_tsp": (5.89, 68.14, 4.29), "curvature_gtsp": (7.60, 54.86, 35.25)}},
        "effort": {1: {"euclidean_tsp": (5.89, 205.33, 1.11), "curvature_gtsp": (7.49, 176.95, 32.16),
                       "joint_gtsp": (7.53, 153.07, 26.58)},
                   9: {"euclidean_tsp": (5.89, 171.67, 1.17), "curvature_gtsp": (7.73, 143.83, 31.98),
                       "joint_gtsp": (8.97, 137.50, 2255.48)},
                   100: {"euclidean_tsp": (5.89, 159.70, 2.47), "curvature_gtsp": (7.61, 131.88, 33.50)}}},
}
THESIS_SAMPLES = {"chair": (1, 3, 100), "toy_car": (1, 9, 100)}
# The thesis's column order, then this implementation's addition (no thesis figures).
TABLE_ORDER = ("euclidean_tsp", "curvature_gtsp", "joint_gtsp", "hierarchical_joint_gtsp")
SHORT = {"euclidean_tsp": "TSP", "curvature_gtsp": "Curvature-GTSP", "joint_gtsp": "Joint-GTSP",
         "hierarchical_joint_gtsp": "Hier. Joint-GTSP"}


def thesis_row(name: str, samples: int) -> int:
    """The thesis's sample count of the row that ours with `samples` is compared to (1, its few, or 100)."""
    return samples if samples in (1, 100) else THESIS_SAMPLES[name][1]


def thesis_figures(name: str, cost_function: str, method: str, samples: int) -> tuple[float, float, float] | None:
    return THESIS_TABLES[name][cost_function][thesis_row(name, samples)].get(method)


def thesis_calc_s(name: str, cost_function: str, method: str, samples: int) -> tuple[float | None, int | None]:
    thesis = thesis_figures(name, cost_function, method, samples)
    return (None, None) if thesis is None else (thesis[2], thesis_row(name, samples))


# The solver's long run against which the default's gap is reported (issue 16, item 2): four independent runs of
# the improver at ten times its iterations, the first from LKH's tour where "auto" takes LKH.
LONG_RUN = {"gtsp_restarts": 4, "gtsp_iterations_per_cluster": 100}


def run_object(scenario, arm, name: str, seeds, sample_counts, joint_max: int, beta: float,
               bar, parameters: GraphParameters, gap_seeds: int = 0) -> list:
    runs = []
    cloud = sample_object_cloud(scenario, name, arm.head_camera_position(scenario.pr2.head_pan_tilt))
    for seed in seeds:
        graph, scene = cloud_graph(cloud, scenario, arm, seed, parameters=parameters)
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
                    angles = np.concatenate([heading_travel_angles_deg(graph, path.poses)
                                             for path in plan.surface_paths])
                    long_run = {}
                    if seed < gap_seeds and cost_function == "task_time" and method != "euclidean_tsp":
                        bar.set_description(f"{name} seed {seed} m={samples} {method}: the solver's long run")
                        long_plan = plan_on_graph(graph, arm, dataclasses.replace(options, **LONG_RUN), scene=scene,
                                                  home_configuration=scenario.pr2.arm_start,
                                                  patch_samples=patch_samples, sampling_time_s=sampling_s)
                        long_run = {"long_run_cost": long_plan.figures.surface_task_time_s,
                                    "long_run_calculation_time_s": long_plan.figures.calculation_time_s}
                    runs.append({"object": name, "seed": seed, "samples": samples, "mean_samples_found": found,
                                 **long_run,
                                 "cost_function": cost_function, "method": method, "path_poses": len(plan.patch_order),
                                 "heading_travel_deg": float(angles.mean()) if len(angles) else 0.0,
                                 "heading_travel_max_deg": float(angles.max()) if len(angles) else 0.0,
                                 "component_sizes": [len(c) for c in graph.components], **vars(plan.figures)})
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
                    "surface_task_time_urdf_s", "surface_effort_rad", "calculation_time_s", "heading_travel_deg",
                    "heading_travel_max_deg", "motion_time_s", "patch_count",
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
    extra = []
    if cost_function == "task_time":
        surface, executed = ("surface_task_time_s", "Task Time [s]"), ("task_time_s", "  executed [s]")
        extra = [("surface_task_time_urdf_s", "  at URDF limits [s]")]
    else:
        surface, executed = ("surface_effort_rad", "Manip. Effort"), ("effort_rad", "  executed")
    print(f"  {'':22}" + "".join(f"{SHORT[r['method']]:>22}" for r in rows))
    for key, label in (("surface_distance_m", "Eucl. Distance [m]"), surface, ("calculation_time_s", "Calc. Time [s]"),
                       *extra, ("heading_travel_deg", "  heading-travel [deg]"),
                       ("heading_travel_max_deg", "  ... largest [deg]"),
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


def cost_key(cost_function: str) -> str:
    return "surface_task_time_s" if cost_function == "task_time" else "surface_effort_rad"


def by_seed(runs: list, name: str, cost_function: str, method: str, samples: int, key: str | None = None) -> dict:
    """{seed: the figure key (default: the cost function's surface figure)} of one table cell."""
    key = key or cost_key(cost_function)
    return {r["seed"]: r[key] for r in runs if (r["object"], r["cost_function"], r["method"], r["samples"])
            == (name, cost_function, method, samples)}


def paired(ours: dict, theirs: dict) -> dict | None:
    """ours - theirs paired by seed: mean, std, relative mean, lower count, t-test and Wilcoxon p (two-sided)."""
    from scipy import stats
    seeds = sorted(set(ours) & set(theirs))
    if not seeds:
        return None
    difference = np.array([ours[s] - theirs[s] for s in seeds])
    relative = np.array([ours[s] / theirs[s] - 1 for s in seeds])
    varied = len(seeds) > 1 and np.ptp(difference) > 0
    return {"seeds": len(seeds), "mean": float(difference.mean()), "std": float(difference.std()),
            "relative": float(relative.mean()), "lower": int((difference < 0).sum()),
            "t_p": float(stats.ttest_rel([ours[s] for s in seeds], [theirs[s] for s in seeds]).pvalue)
            if varied else float("nan"),
            "wilcoxon_p": float(stats.wilcoxon(difference).pvalue) if varied and (difference != 0).any()
            else float("nan")}


def print_hundred_against_joint(runs: list, name: str, cost_function: str, joint_samples: int) -> list[dict]:
    """The thesis's last claim of Sec. 4.4: with 100 samples the hierarchical planner beats the Joint-GTSP at its
    largest sample count. Per seed (same graph), for the Curvature-GTSP and the hierarchical Joint-GTSP."""
    joint = by_seed(runs, name, cost_function, "joint_gtsp", joint_samples)
    tests = []
    for method in ("curvature_gtsp", "hierarchical_joint_gtsp"):
        test = paired(by_seed(runs, name, cost_function, method, 100), joint)
        if test is None:
            continue
        print(f"  {SHORT[method]}(100) - Joint-GTSP({joint_samples}), {name} {cost_function}: "
              f"{test['mean']:+.2f} ± {test['std']:.2f} ({100 * test['relative']:+.1f} %), lower on {test['lower']} "
              f"of {test['seeds']} seeds; paired t-test p {test['t_p']:.3g}, Wilcoxon p {test['wilcoxon_p']:.3g}")
        tests.append({"object": name, "cost_function": cost_function, "method": method,
                      "joint_samples": joint_samples, **test})
    return tests


def ratio_rows(runs: list, name: str, cost_function: str, sample_counts) -> list[dict]:
    """Every (method, samples) cell as a ratio to the Joint-GTSP with one sample on the same seed (Tables 4.1/4.2
    are read this way: our objects, arm and units differ, the ratios are what carries over); thesis beside."""
    joint_one = by_seed(runs, name, cost_function, "joint_gtsp", 1)
    joint_one_m = by_seed(runs, name, cost_function, "joint_gtsp", 1, "surface_distance_m")
    thesis_one = thesis_figures(name, cost_function, "joint_gtsp", 1)
    rows = []
    for method in TABLE_ORDER:
        for samples in sample_counts:
            cost = by_seed(runs, name, cost_function, method, samples)
            seeds = sorted(set(cost) & set(joint_one))
            if not seeds:
                continue
            metres = by_seed(runs, name, cost_function, method, samples, "surface_distance_m")
            ratio = np.array([cost[s] / joint_one[s] for s in seeds])
            distance = np.array([metres[s] / joint_one_m[s] for s in seeds])
            thesis = thesis_figures(name, cost_function, method, samples)
            rows.append({"method": method, "samples": samples, "seeds": len(seeds),
                         "cost_ratio": (float(ratio.mean()), float(ratio.std())),
                         "distance_ratio": (float(distance.mean()), float(distance.std())),
                         "thesis_samples": thesis_row(name, samples) if thesis else None,
                         "thesis_cost_ratio": thesis[1] / thesis_one[1] if thesis else None,
                         "thesis_distance_ratio": thesis[0] / thesis_one[0] if thesis else None})
    return rows


def print_solver_gaps(runs: list) -> list[dict]:
    """The default solver's surface task time above the long run's (LONG_RUN) on the same graph and samples."""
    cells = sorted({(r["object"], r["method"], r["samples"]) for r in runs if "long_run_cost" in r})
    rows = []
    if cells:
        print(f"\nThe GTSP solver's gap against a long run ({LONG_RUN}), task time, paired by seed:")
    for name, method, samples in cells:
        chosen = [r for r in runs if (r["object"], r["method"], r["samples"]) == (name, method, samples)
                  and "long_run_cost" in r]
        gap = np.array([r["surface_task_time_s"] / r["long_run_cost"] - 1 for r in chosen])
        seconds = np.array([r["calculation_time_s"] for r in chosen])
        long_seconds = np.array([r["long_run_calculation_time_s"] for r in chosen])
        rows.append({"object": name, "method": method, "samples": samples, "seeds": len(chosen),
                     "gap_mean": float(gap.mean()), "gap_max": float(gap.max()),
                     "seconds": float(seconds.mean()), "long_run_seconds": float(long_seconds.mean())})
        print(f"  {name:8} {SHORT[method] + f'({samples})':24} gap {100 * gap.mean():+6.2f} % (largest "
              f"{100 * gap.max():+6.2f} %) over {len(chosen)} seeds; {seconds.mean():6.1f} s against "
              f"{long_seconds.mean():6.1f} s")
    return rows


def print_ratios(name: str, cost_function: str, rows: list[dict]) -> None:
    what = "task time" if cost_function == "task_time" else "effort"
    print(f"\n{name}, {what} and distance as ratios to the Joint-GTSP(1) of the same seed (thesis beside):")
    print(f"  {'':24}{what + ' ours':>18}{'thesis':>8}{'distance ours':>18}{'thesis':>8}")
    for row in rows:
        label = f"{SHORT[row['method']]}({row['samples']})"
        if row["thesis_samples"] not in (None, row["samples"]):
            label += f" ~ ({row['thesis_samples']})"
        thesis_cost = "—" if row["thesis_cost_ratio"] is None else f"{row['thesis_cost_ratio']:.2f}"
        thesis_m = "—" if row["thesis_distance_ratio"] is None else f"{row['thesis_distance_ratio']:.2f}"
        print(f"  {label:24}{row['cost_ratio'][0]:11.2f} ± {row['cost_ratio'][1]:4.2f}{thesis_cost:>8}"
              f"{row['distance_ratio'][0]:11.2f} ± {row['distance_ratio'][1]:4.2f}{thesis_m:>8}")


def thesis_claims(runs: list, name: str, cost_function: str, sample_counts, joint_samples: int) -> list[dict]:
    """The claims of Sec. 4.4's text, each judged on this run by the seeds paired: it holds when the paired mean
    difference is below zero (the seeds it holds on and the tests' p-values are printed beside)."""
    def cell(method, samples, key=None):
        return by_seed(runs, name, cost_function, method, samples, key)
    claims = []

    def claim(text, ours, theirs):
        test = paired(ours, theirs)
        if test is not None:
            claims.append({"object": name, "cost_function": cost_function, "claim": text,
                           "holds": test["mean"] < 0, **test})
    few = [m for m in sample_counts if 1 < m <= joint_samples]
    for samples in [1] + few:
        for method in ("curvature_gtsp", "joint_gtsp"):
            claim(f"TSP({samples}) has the shortest path: shorter than {SHORT[method]}({samples})",
                  cell("euclidean_tsp", samples, "surface_distance_m"), cell(method, samples, "surface_distance_m"))
            claim(f"{SHORT[method]}({samples}) costs less than TSP({samples})",
                  cell(method, samples), cell("euclidean_tsp", samples))
        claim(f"Joint-GTSP({samples}) costs less than Curvature-GTSP({samples})",
              cell("joint_gtsp", samples), cell("curvature_gtsp", samples))
    for samples in few:
        claim(f"Joint-GTSP({samples}) costs less than Joint-GTSP(1)", cell("joint_gtsp", samples),
              cell("joint_gtsp", 1))
    if 100 in sample_counts and few:
        claim(f"Curvature-GTSP(100) costs less than Joint-GTSP({max(few)})", cell("curvature_gtsp", 100),
              cell("joint_gtsp", max(few)))
        claim("Curvature-GTSP(100) costs less than TSP(100)", cell("curvature_gtsp", 100),
              cell("euclidean_tsp", 100))
    counts = sorted(sample_counts)
    for fewer, more in zip(counts, counts[1:]):
        claim(f"Curvature-GTSP({more}) costs no more than Curvature-GTSP({fewer})", cell("curvature_gtsp", more),
              cell("curvature_gtsp", fewer))
    for row in claims:
        print(f"  {'holds' if row['holds'] else 'FAILS':6} {row['claim']}: {row['mean']:+.2f} "
              f"({100 * row['relative']:+.1f} %), lower on {row['lower']} of {row['seeds']} seeds, "
              f"t-test p {row['t_p']:.3g}")
    return claims


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repetitions", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0,
                        help="seeds first-seed .. first-seed + repetitions - 1 (to split a run over processes)")
    parser.add_argument("--objects", nargs="+", default=["chair", "toy_car"], choices=["chair", "toy_car"])
    parser.add_argument("--samples", type=int, nargs="+", default=None,
                        help="IK samples per pose (default: the thesis's, chair 1 3 100, toy car 1 9 100)")
    parser.add_argument("--joint-max-samples", type=int, default=9, help="largest sample count for the Joint-GTSP")
    parser.add_argument("--beta", type=float, default=DEFAULT_BETA,
                        help="Curvature-GTSP weight of rotation against distance in metres (Eq. 4.6; thesis 0.9)")
    parser.add_argument("--radius", type=float, default=GraphParameters.radius_m,
                        help="the graph's neighbourhood radius in m (thesis 0.10)")
    parser.add_argument("--neighbours", type=int, default=GraphParameters.k,
                        help="the graph's k nearest neighbours (thesis 8)")
    parser.add_argument("--solver-gap-seeds", type=int, default=0,
                        help="re-solve the GTSP cells (task time) of the first N seeds with a long run and report the "
                             "default's gap")
    parser.add_argument("--out", default="coverage_tables", help="result name under results/benchmarks/")
    parser.add_argument("--quick", action="store_true", help="one repetition with 1 and 3 samples (development)")
    parser.add_argument("--summarise", nargs="+", metavar="JSON",
                        help="the tables again from the runs of these results (e.g. one per object, run side by side)")
    args = parser.parse_args()
    parameters = GraphParameters(k=args.neighbours, radius_m=args.radius)
    if args.quick:
        args.repetitions, args.samples = 1, [1, 3]
    if args.summarise:
        runs, sources = [], []
        for source in args.summarise:
            loaded = json.loads(Path(source).read_text())
            runs += loaded["runs"]
            sources.append({"file": source, "arguments": loaded["arguments"]})
        args.objects = [name for name in ("chair", "toy_car") if any(r["object"] == name for r in runs)]
        args.radius, args.neighbours = (sources[0]["arguments"].get(key, default) for key, default in
                                        (("radius", args.radius), ("neighbours", args.neighbours)))
        sample_counts = {name: sorted({r["samples"] for r in runs if r["object"] == name}) for name in args.objects}
        report(runs, args, sample_counts, {"sources": sources})
        return
    sample_counts = {name: args.samples or list(THESIS_SAMPLES[name]) for name in args.objects}
    scenario = find_scenario(DEFAULT_PR2_SCENARIO)
    arm = arm_for_scenario(scenario)
    total = sum(args.repetitions * len(sample_counts[name]) * len(COST_FUNCTIONS) * len(METHODS)
                for name in args.objects)
    runs = []
    with tqdm(total=total, file=sys.stderr) as bar:
        for name in args.objects:
            runs += run_object(scenario, arm, name, range(args.first_seed, args.first_seed + args.repetitions),
                               sample_counts[name],
                               args.joint_max_samples, args.beta, bar, parameters, args.solver_gap_seeds)
    report(runs, args, sample_counts, {"machine": machine(),
                                       "versions": versions("numpy", "scipy", "pin", "coal", "elkai", "numba")})


def markdown(tables: dict, ratios: dict, claims: list, tests: list, gaps: list, objects, sample_counts) -> str:
    """The tables, ratios, claims and tests as Markdown (for docs/results.md)."""
    lines = []
    for name in objects:
        for cost_function in ("task_time", "effort"):
            unit = "task time s (2 rad/s)" if cost_function == "task_time" else "effort rad"
            lines += [f"**{name}, {cost_function}**: distance m / {unit} / calc s (thesis calc s, thesis / ours); "
                      "heading-travel angle deg", "",
                      "| samples | " + " | ".join(SHORT[m] for m in TABLE_ORDER) + " |",
                      "|---:|" + "---|" * len(TABLE_ORDER)]
            for samples in sample_counts[name]:
                rows = {r["method"]: r for r in tables[f"{name}/{cost_function}/{samples}"]}
                cells = []
                for method in TABLE_ORDER:
                    r = rows.get(method)
                    if r is None:
                        cells.append("not run")
                        continue
                    cost = r[cost_key(cost_function)]
                    cell = (f"{r['surface_distance_m'][0]:.2f} / {cost[0]:.2f} ± {cost[1]:.2f} / "
                            f"{r['calculation_time_s'][0]:.2f}")
                    if r["thesis_calc_s"] is not None:
                        cell += f" ({r['thesis_calc_s']:.2f}, {r['thesis_calc_s'] / r['calculation_time_s'][0]:.0f}x)"
                    cells.append(cell + f"; {r['heading_travel_deg'][0]:.1f}")
                lines.append(f"| {samples} | " + " | ".join(cells) + " |")
            lines += ["", f"{name}, {cost_function}: ratios to the Joint-GTSP(1) of the same seed", "",
                      "| cell | cost ours | cost thesis | distance ours | distance thesis |",
                      "|---|---:|---:|---:|---:|"]
            for row in ratios[f"{name}/{cost_function}"]:
                label = f"{SHORT[row['method']]}({row['samples']})"
                if row["thesis_samples"] not in (None, row["samples"]):
                    label += f" ~ thesis ({row['thesis_samples']})"
                thesis_cost = "—" if row["thesis_cost_ratio"] is None else f"{row['thesis_cost_ratio']:.2f}"
                thesis_m = "—" if row["thesis_distance_ratio"] is None else f"{row['thesis_distance_ratio']:.2f}"
                lines.append(f"| {label} | {row['cost_ratio'][0]:.2f} ± {row['cost_ratio'][1]:.2f} | {thesis_cost} | "
                             f"{row['distance_ratio'][0]:.2f} ± {row['distance_ratio'][1]:.2f} | {thesis_m} |")
            lines.append("")
    lines += ["| object, cost | claim of Sec. 4.4 | holds | paired mean difference | lower on | t-test p |",
              "|---|---|---|---|---|---:|"]
    for c in claims:
        lines.append(f"| {c['object']}, {c['cost_function']} | {c['claim']} | {'yes' if c['holds'] else '**no**'} | "
                     f"{c['mean']:+.2f} ({100 * c['relative']:+.1f} %) | {c['lower']} of {c['seeds']} | "
                     f"{c['t_p']:.2g} |")
    lines += ["", "| comparison | object, cost | difference | lower on | t-test p | Wilcoxon p |",
              "|---|---|---|---|---:|---:|"]
    for t in tests:
        lines.append(f"| {SHORT[t['method']]}(100) - Joint-GTSP({t['joint_samples']}) | {t['object']}, "
                     f"{t['cost_function']} | {t['mean']:+.2f} ± {t['std']:.2f} ({100 * t['relative']:+.1f} %) | "
                     f"{t['lower']} of {t['seeds']} | {t['t_p']:.2g} | {t['wilcoxon_p']:.2g} |")
    if gaps:
        lines += ["", "| object | cell | gap to the long run | largest | s | long run s |",
                  "|---|---|---:|---:|---:|---:|"]
        for g in gaps:
            lines.append(f"| {g['object']} | {SHORT[g['method']]}({g['samples']}) | {100 * g['gap_mean']:+.2f} % | "
                         f"{100 * g['gap_max']:+.2f} % | {g['seconds']:.1f} | {g['long_run_seconds']:.1f} |")
    return "\n".join(lines) + "\n"


def report(runs: list, args: argparse.Namespace, sample_counts: dict, provenance: dict) -> None:
    """Print every table, ratio, claim and test of the runs and write them with the runs to results/benchmarks."""
    tables = {}
    for name in args.objects:
        for cost_function in ("task_time", "effort"):
            for samples in sample_counts[name]:
                rows = summarise(runs, name, samples, cost_function)
                tables[f"{name}/{cost_function}/{samples}"] = rows
                print_table(name, samples, cost_function, rows)
    ratios, claims, tests = {}, [], []
    for name in args.objects:
        for cost_function in ("task_time", "effort"):
            ratios[f"{name}/{cost_function}"] = ratio_rows(runs, name, cost_function, sample_counts[name])
            print_ratios(name, cost_function, ratios[f"{name}/{cost_function}"])
    print("\nThe claims of Sec. 4.4, paired by seed:")
    for name in args.objects:
        for cost_function in ("task_time", "effort"):
            print(f" {name}, {cost_function}:")
            claims += thesis_claims(runs, name, cost_function, sample_counts[name], args.joint_max_samples)
    print("\nWith 100 IK samples against the Joint-GTSP at its largest sample count (paired by seed):")
    for name in args.objects:
        few = [m for m in sample_counts[name] if 1 < m <= args.joint_max_samples]
        if 100 in sample_counts[name] and few:
            for cost_function in ("task_time", "effort"):
                tests += print_hundred_against_joint(runs, name, cost_function, max(few))
    gaps = print_solver_gaps(runs)
    sizes = {name: sorted({tuple(r.get("component_sizes", ())) for r in runs if r["object"] == name})
             for name in args.objects}
    for name, found in sizes.items():
        shown = "; ".join(", ".join(str(n) for n in sizes_) for sizes_ in found[:3])
        print(f"{name}: components of the graph (radius {args.radius} m, k {args.neighbours}) over the seeds: "
              f"{shown}{' ...' if len(found) > 3 else ''}")
    path = write_result(args.out, {"tables": tables, "ratios": ratios, "claims": claims, "hundred_vs_joint": tests,
                                   "solver_gaps": gaps, "runs": runs, "arguments": vars(args), **provenance})
    with atomic_write(path.with_suffix(".md")) as handle:
        handle.write(markdown(tables, ratios, claims, tests, gaps, args.objects, sample_counts))
    print(f"\nwrote {path} and {path.with_suffix('.md')}")


if __name__ == "__main__":
    main()

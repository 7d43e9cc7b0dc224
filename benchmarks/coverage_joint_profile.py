"""Benchmark: where each coverage method's joint motion goes (thesis Fig. 4.4) and whether the Curvature-GTSP's
premise holds here (Sec. 4.2: the sponge's rotation, Eq. 4.5, stands in for the wrist roll's effort).

    PYTHONPATH=src/cleanbot_coverage:src/cleanbot_models:src/cleanbot_sim:src/cleanbot_tools \
        .venv/bin/python benchmarks/coverage_joint_profile.py [--objects chair toy_car] [--repetitions 3] \
        [--samples 1 3] [--cost effort] [--beta 0.9] [--second-stage-samples 100]

For every object, seed and IK sample count the three planners run on one graph (as in coverage_tables.py: the
graph of the simulated head camera's cloud of the object, cleanbot_sim.object_scanner), and
their surface paths are measured leg by leg (cleanbot_coverage.joint_profile). Printed per object and sample
count, means over the seeds: the surface distance and cost, the effort of every joint (Eq. 4.2 split by joint,
Fig. 4.4's end points), the sponge's total rotation (sum of Eq. 4.5), the wrist roll's displacement per radian of
sponge rotation (1: Eq. 4.6 measures the wrist roll), and the forearm + wrist roll displacement on legs whose
wrist flex is within --near-straight of the straight wrist, against the sponge's rotation there. Then the share
of the Joint-GTSP's effort gain over the TSP that lies in the wrist roll (the thesis's reason for Sec. 4.2).
Last, the two steps of Sec. 4.2 apart: every method's poses (its patch order and sponge directions) given the
Curvature-GTSP's second step, the Fig. 4.5 layered shortest path over --second-stage-samples IK samples, so that
the orders are compared under the same joint optimisation.

Writes results/benchmarks/coverage_joint_profile.json and, for the first seed and sample count of each object,
results/benchmarks/coverage_joint_profile_<object>.png (Fig. 4.4's cumulative joint displacement, one panel per
method).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).parent))
from common import RESULTS, machine, versions, write_result  # noqa: E402

from cleanbot_coverage.arm_collision import ArmCollision  # noqa: E402
from cleanbot_coverage.arm_motion import ComponentPath  # noqa: E402
from cleanbot_coverage.coverage_plan import (  # noqa: E402
    PlannerOptions,
    arm_for_scenario,
    cloud_graph,
    joints_along_poses,
    plan_on_graph,
)
from cleanbot_coverage.euclidean_graph import patch_ik_samples  # noqa: E402
from cleanbot_coverage.joint_costs import COST_FUNCTIONS, DEFAULT_BETA, joint_cost  # noqa: E402
from cleanbot_coverage.joint_profile import joint_profile  # noqa: E402
from cleanbot_coverage.plots import plot_joint_displacement  # noqa: E402
from cleanbot_models.scenario import DEFAULT_PR2_SCENARIO, find_scenario  # noqa: E402
from cleanbot_sim.object_scanner import sample_object_cloud  # noqa: E402

SHORT = {"euclidean_tsp": "TSP", "curvature_gtsp": "Curvature-GTSP", "joint_gtsp": "Joint-GTSP"}
TABLE_ORDER = ("euclidean_tsp", "curvature_gtsp", "joint_gtsp")


def measure(profile, plan, near_straight_rad: float) -> dict:
    wrist_near, rotation_near = profile.wrist_effort_near_straight(near_straight_rad)
    return {"surface_distance_m": plan.figures.surface_distance_m,
            "surface_task_time_s": plan.figures.surface_task_time_s,
            "surface_effort_rad": plan.figures.surface_effort_rad,
            "effort_by_joint_rad": profile.effort_by_joint().tolist(),
            "time_by_joint_s": profile.time_by_joint().tolist(),
            "sponge_rotation_rad": float(profile.sponge_rotation_rad.sum()),
            "wrist_roll_per_sponge_rotation": profile.wrist_roll_per_sponge_rotation,
            "rolls_near_straight_rad": wrist_near, "sponge_rotation_near_straight_rad": rotation_near,
            "legs": len(profile.leg_time_s),
            "legs_near_straight": int((profile.wrist_flex_rad < near_straight_rad).sum())}


def second_stage_cost(graph, arm, plan, patch_samples, cost_function: str, arm_collision) -> float:
    """The plan's poses, joints chosen anew by Fig. 4.5 over patch_samples: the surface cost in the plan's units."""
    velocity, continuous = plan.options.task_time_velocities(arm), arm.limits.continuous

    def cost(a, b):
        return joint_cost(cost_function, a, b, velocity, continuous)

    paths = [ComponentPath(path.poses, joints_along_poses(graph, arm, path.poses, patch_samples, cost, arm_collision))
             for path in plan.surface_paths if len(path.poses) > 1]
    profile = joint_profile(graph, arm, paths, velocity)
    return float(profile.displacement_rad.sum() if cost_function == "effort" else profile.leg_time_s.sum())


def print_second_stage(name: str, cost: str, rows: dict, second_samples: int) -> None:
    own = "surface_effort_rad" if cost == "effort" else "surface_task_time_s"
    print(f"\n{name}, cost {cost}: each method's poses with the Fig. 4.5 step over {second_samples} IK samples "
          f"(means over the seeds; in brackets the planner's own figure)")
    for samples, by_method in sorted(rows.items()):
        cells = [f"{SHORT[m]} {np.mean([r['second_stage_cost'] for r in runs]):7.2f} "
                 f"({np.mean([r[own] for r in runs]):.2f})"
                 for m in TABLE_ORDER if (runs := by_method.get(m))]
        print(f"  poses planned with {samples:3d} samples: " + "   ".join(cells))


def print_table(name: str, samples: int, cost: str, rows: dict[str, list[dict]], joint_names) -> None:
    seeds = len(next(iter(rows.values())))
    print(f"\n{name}, {samples} IK samples, cost {cost} (means over {seeds} seeds)")
    joints = "".join(f"{'q' + str(j + 1):>7}" for j in range(len(joint_names)))
    print(f"  {'':15}{'dist m':>7}{'cost':>8}{joints}{'sum Phi':>9}{'q7/Phi':>8}{'near-straight q5+q7 / Phi':>28}")
    for method in TABLE_ORDER:
        if method not in rows:
            continue
        runs = rows[method]
        mean = {k: np.mean([r[k] for r in runs], axis=0) for k in runs[0]}
        figure = mean["surface_effort_rad"] if cost == "effort" else mean["surface_task_time_s"]
        print(f"  {SHORT[method]:15}{mean['surface_distance_m']:7.2f}{figure:8.2f}"
              + "".join(f"{v:7.1f}" for v in mean["effort_by_joint_rad"])
              + f"{mean['sponge_rotation_rad']:9.1f}{mean['wrist_roll_per_sponge_rotation']:8.2f}"
              + f"{mean['rolls_near_straight_rad']:14.1f} / {mean['sponge_rotation_near_straight_rad']:5.1f}"
              + f" ({mean['legs_near_straight']:.0f} of {mean['legs']:.0f} legs)")
    print("  (" + ", ".join(f"q{j + 1} {n.removeprefix('r_').removesuffix('_joint')}"
                            for j, n in enumerate(joint_names)) + ")")
    if "euclidean_tsp" in rows and "joint_gtsp" in rows:
        tsp = np.mean([r["effort_by_joint_rad"] for r in rows["euclidean_tsp"]], axis=0)
        joint = np.mean([r["effort_by_joint_rad"] for r in rows["joint_gtsp"]], axis=0)
        gain = tsp.sum() - joint.sum()
        if gain > 0:
            print(f"  Joint-GTSP's effort gain over the TSP: {gain:.1f} rad, of which the wrist roll (q7) "
                  f"{100 * (tsp[-1] - joint[-1]) / gain:.0f} % (Fig. 4.4's observation)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", nargs="+", default=["chair", "toy_car"], choices=["chair", "toy_car"])
    parser.add_argument("--repetitions", type=int, default=3)
    parser.add_argument("--samples", type=int, nargs="+", default=[1, 3], help="IK samples per pose")
    parser.add_argument("--cost", default="effort", choices=COST_FUNCTIONS,
                        help="the GTSPs' cost (Fig. 4.4 shows displacement, i.e. effort)")
    parser.add_argument("--beta", type=float, default=DEFAULT_BETA, help="Curvature-GTSP's Eq. 4.6 weight")
    parser.add_argument("--near-straight", type=float, default=0.6,
                        help="|wrist flex| [rad] below which a leg counts as near the straight wrist")
    parser.add_argument("--joint-max-samples", type=int, default=9, help="largest sample count for the Joint-GTSP")
    parser.add_argument("--second-stage-samples", type=int, default=100,
                        help="IK samples of the Fig. 4.5 step run on every method's poses (0: skip)")
    args = parser.parse_args()
    if args.repetitions < 1 or min(args.samples) < 1 or args.second_stage_samples < 0:
        parser.error("--repetitions and --samples must be at least 1, --second-stage-samples not negative")
    scenario = find_scenario(DEFAULT_PR2_SCENARIO)
    arm = arm_for_scenario(scenario)
    viewpoint = arm.head_camera_position(scenario.pr2.head_pan_tilt)
    results, figures = {}, []
    total = len(args.objects) * args.repetitions * len(args.samples) * len(TABLE_ORDER)
    with tqdm(total=total, file=sys.stderr) as bar:
        for name in args.objects:
            cloud = sample_object_cloud(scenario, name, viewpoint)
            for seed in range(args.repetitions):
                graph, scene = cloud_graph(cloud, scenario, arm, seed)
                components = np.concatenate(graph.components)
                arm_collision = ArmCollision(arm, scene) if graph.parameters.check_arm_links else None
                second = (patch_ik_samples(graph, arm, args.second_stage_samples, np.random.default_rng(seed),
                                           components) if args.second_stage_samples else None)
                for samples in args.samples:
                    # The same seed samples the same solutions: the second step's set serves its own count.
                    patch_samples = (second if samples == args.second_stage_samples else
                                     patch_ik_samples(graph, arm, samples, np.random.default_rng(seed), components))
                    profiles = {}
                    for method in TABLE_ORDER:
                        bar.set_description(f"{name} seed {seed} m={samples} {method}")
                        bar.update()
                        if method == "joint_gtsp" and samples > args.joint_max_samples:
                            continue
                        options = PlannerOptions(method=method, cost_function=args.cost, ik_samples=samples,
                                                 seed=seed, beta=args.beta)
                        plan = plan_on_graph(graph, arm, options, scene=scene,
                                             home_configuration=scenario.pr2.arm_start, patch_samples=patch_samples)
                        profiles[method] = joint_profile(graph, arm, plan.surface_paths,
                                                         options.task_time_velocities(arm))
                        row = {"seed": seed, **measure(profiles[method], plan, args.near_straight)}
                        if second is not None:
                            row["second_stage_cost"] = second_stage_cost(graph, arm, plan, second, args.cost,
                                                                         arm_collision)
                        results.setdefault(f"{name}/{samples}", {}).setdefault(method, []).append(row)
                    if seed == 0 and samples == args.samples[0]:
                        figures.append(plot_joint_displacement(
                            RESULTS / f"coverage_joint_profile_{name}.png",
                            {SHORT[m]: p for m, p in profiles.items()},
                            f"{name}, seed 0, {samples} IK sample(s), cost {args.cost}"))
    for key, rows in results.items():
        name, samples = key.split("/")
        print_table(name, int(samples), args.cost, rows, arm.joint_names)
    if args.second_stage_samples:
        for name in args.objects:
            print_second_stage(name, args.cost, {int(k.split("/")[1]): rows for k, rows in results.items()
                                                 if k.split("/")[0] == name}, args.second_stage_samples)
    path = write_result("coverage_joint_profile", {"results": results, "arguments": vars(args),
                                                   "joint_names": list(arm.joint_names), "machine": machine(),
                                                   "versions": versions("numpy", "scipy", "pin", "numba")})
    print(f"\nwrote {path}" + "".join(f"\nwrote {figure}" for figure in figures))


if __name__ == "__main__":
    main()

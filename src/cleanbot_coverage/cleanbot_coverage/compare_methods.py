"""compare_coverage_methods: plan the coverage of one object's cloud with several methods and print the figures of
thesis Tables 4.1/4.2 side by side (the main job runs it for the chair).

    scan_object --object chair --output chair_cloud.npy          (the simulator's head camera, cleanbot_sim)
    ros2 run cleanbot_coverage compare_coverage_methods --object chair --cloud chair_cloud.npy \\
        --methods euclidean_tsp curvature_gtsp

The cloud (.npy N x 3, or a PLY / PCD file, world frame) is what the PR2 head camera saw of --object; the scenario
(default "objects") gives the scene it stands in and the PR2's base pose, as a real robot's map and state would.
Every method plans on the same patches and graph (same seed), so the rows differ only by the planner.
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from cleanbot_tools.errors import UserError
from cleanbot_tools.files import atomic_write


def build_parser() -> argparse.ArgumentParser:
    from cleanbot_coverage.coverage_plan import COST_FUNCTIONS, METHODS
    from cleanbot_models.scenario import DEFAULT_PR2_SCENARIO
    parser = argparse.ArgumentParser(prog="compare_coverage_methods", description=__doc__.split("\n\n")[0])
    parser.add_argument("--cloud", required=True, help="the object's cloud: .npy (N x 3), .ply or .pcd, world frame")
    parser.add_argument("--object", default="chair",
                        help="the scenario object the cloud shows (chair, toy_car, or a part name)")
    parser.add_argument("--scenario", default=DEFAULT_PR2_SCENARIO,
                        help="scenario of the scene and the PR2 (config/scenarios/<name>.yaml or a path)")
    parser.add_argument("--methods", nargs="+", default=["euclidean_tsp", "curvature_gtsp"], choices=METHODS)
    parser.add_argument("--cost", default="task_time", choices=COST_FUNCTIONS,
                        help="Eq. 4.3 task time or Eq. 4.2 effort")
    parser.add_argument("--ik-samples", type=int, default=3, help="IK samples per patch")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", default="", help="write the figures as JSON here ('' = no)")
    return parser


def compare(args: argparse.Namespace) -> tuple[list[dict], int]:
    """Per method, its figures; and the number of points of the cloud."""
    from tqdm import tqdm

    from cleanbot_coverage.coverage_plan import CoveragePlanningError, PlannerOptions, plan_coverage
    from cleanbot_coverage.surface_patches import read_point_cloud
    from cleanbot_models.scenario import find_scenario, object_parts

    scenario = find_scenario(args.scenario)
    try:
        object_parts(scenario, args.object)
        cloud = read_point_cloud(args.cloud)
        options = [PlannerOptions(method=method, cost_function=args.cost, ik_samples=args.ik_samples, seed=args.seed)
                   for method in args.methods]
    except ValueError as exc:
        raise UserError(str(exc)) from None
    rows = []
    for option in tqdm(options, desc="methods", file=sys.stderr):
        try:
            plan = plan_coverage(cloud, option, scenario)
        except CoveragePlanningError as exc:
            raise UserError(f"{option.method}: {exc}") from None
        rows.append({"method": option.method, "points": len(cloud), **asdict(plan.figures)})
    return rows, len(cloud)


def main(argv: list[str] | None = None) -> int:
    from cleanbot_tools.ament import ensure_ament_prefix
    ensure_ament_prefix()
    args = build_parser().parse_args(argv)
    try:
        rows, points = compare(args)
    except UserError as exc:
        print(f"compare_coverage_methods: error: {exc}", file=sys.stderr)
        return 2
    print(f"coverage of '{args.object}' ({points} points of {args.cloud}; {rows[0]['patch_count']} patches, "
          f"{rows[0]['reachable_patch_count']} reachable), cost {args.cost}, {args.ik_samples} IK samples, "
          f"seed {args.seed}")
    # The thesis's table figures are those of the planned surface path; the executed motion adds the dense legs
    # and the transfers between components.
    print(f"{'method':>16} {'planned':>7} {'distance m':>10} {'task time s':>11} {'effort rad':>10} "
          f"{'executed s':>10} {'colliding':>9} {'arm hits':>8} {'calc s':>7} {'motion s':>8}")
    for r in rows:
        print(f"{r['method']:>16} {r['planned_patch_count']:>7} {r['surface_distance_m']:>10.3f} "
              f"{r['surface_task_time_s']:>11.2f} {r['surface_effort_rad']:>10.2f} {r['task_time_s']:>10.2f} "
              f"{r['colliding_pose_count']:>9} {r['arm_colliding_pose_count']:>8} {r['calculation_time_s']:>7.1f} "
              f"{r['motion_time_s']:>8.1f}")
    if args.output:
        with atomic_write(Path(args.output)) as handle:
            json.dump({"object": args.object, "cloud": str(args.cloud), "scenario": args.scenario,
                       "cost": args.cost, "ik_samples": args.ik_samples, "seed": args.seed, "rows": rows},
                      handle, indent=2, default=float)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

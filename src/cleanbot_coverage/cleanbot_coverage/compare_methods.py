"""compare_coverage_methods: plan the coverage of one simulator object with several methods and print the
figures of thesis Tables 4.1/4.2 side by side (the main job runs it for the chair).

    ros2 run cleanbot_coverage compare_coverage_methods --object chair --methods euclidean_tsp curvature_gtsp

The object's cloud is what the PR2 head camera sees of it in the "objects" scenario; every method plans on the
same patches and graph (same seed), so the rows differ only by the planner.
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
    parser = argparse.ArgumentParser(prog="compare_coverage_methods", description=__doc__.split("\n\n")[0])
    parser.add_argument("--object", default="chair", help="scenario object (chair, toy_car, or a part name)")
    parser.add_argument("--methods", nargs="+", default=["euclidean_tsp", "curvature_gtsp"], choices=METHODS)
    parser.add_argument("--cost", default="task_time", choices=COST_FUNCTIONS, help="Eq. 4.3 task time or Eq. 4.2 effort")
    parser.add_argument("--ik-samples", type=int, default=3, help="IK samples per patch")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", default="", help="write the figures as JSON here ('' = no)")
    return parser


def compare(args: argparse.Namespace) -> list[dict]:
    from tqdm import tqdm

    from cleanbot_coverage.coverage_plan import (CoveragePlanningError, arm_for_scenario, default_scenario,
                                                 plan_coverage)
    from cleanbot_coverage.euclidean_graph import sample_object_cloud

    scenario = default_scenario()
    viewpoint = arm_for_scenario(scenario).head_camera_position(scenario.pr2.head_pan_tilt)
    try:
        cloud = sample_object_cloud(scenario, args.object, viewpoint)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    rows = []
    for method in tqdm(args.methods, desc="methods", file=sys.stderr):
        try:
            plan = plan_coverage(cloud, method=method, cost_function=args.cost, ik_samples=args.ik_samples,
                                 scenario=scenario, viewpoint=viewpoint, seed=args.seed)
        except CoveragePlanningError as exc:
            raise UserError(f"{method}: {exc}") from None
        rows.append({"method": method, "points": len(cloud), **asdict(plan.figures)})
    return rows


def main(argv: list[str] | None = None) -> int:
    from cleanbot_tools.ament import ensure_ament_prefix
    ensure_ament_prefix()
    args = build_parser().parse_args(argv)
    try:
        if args.ik_samples < 1:
            raise UserError("--ik-samples must be at least 1")
        rows = compare(args)
    except UserError as exc:
        print(f"compare_coverage_methods: error: {exc}", file=sys.stderr)
        return 2
    print(f"coverage of '{args.object}' ({rows[0]['points']} points; {rows[0]['patch_count']} patches, "
          f"{rows[0]['reachable_patch_count']} reachable), cost {args.cost}, {args.ik_samples} IK samples, seed {args.seed}")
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
            json.dump({"object": args.object, "cost": args.cost, "ik_samples": args.ik_samples, "seed": args.seed,
                       "rows": rows}, handle, indent=2, default=float)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

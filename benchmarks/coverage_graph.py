"""Benchmark: the surface model and Euclidean graph of the simulator's two objects (thesis Sec. 4.1.1-4.1.2), and
the cost of one IK call of the PR2 right arm.

    PYTHONPATH=src/cleanbot_coverage:src/cleanbot_models:src/cleanbot_sim:src/cleanbot_tools \
        .venv/bin/python benchmarks/coverage_graph.py [--spacing 0.01] [--noise 0.0] [--seed 0]

For each object of config/scenarios/objects.yaml (chair, toy_car): cloud points seen from the simulated head camera
(cleanbot_sim.object_scanner), patch candidates and selected patches, reachable patches, kept and rejected edges,
connected components, and the time of each stage. Then IK timings: a cold solve (no seed), a warm solve (seeded 0.05
rad away), an unreachable pose, and null-space sampling of 1, 3 and 100 solutions per pose. Prints tables and writes
results/benchmarks/coverage_graph.json.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import machine, versions, write_result  # noqa: E402

from cleanbot_coverage.arm_kinematics import Pr2RightArm, surface_tool_pose  # noqa: E402
from cleanbot_coverage.collision_scene import CollisionScene  # noqa: E402
from cleanbot_coverage.euclidean_graph import build_euclidean_graph, patch_ik_samples  # noqa: E402
from cleanbot_coverage.surface_patches import surface_patches  # noqa: E402
from cleanbot_models.scenario import DEFAULT_PR2_SCENARIO, find_scenario  # noqa: E402
from cleanbot_sim.object_scanner import sample_object_cloud  # noqa: E402


def graph_figures(scenario, arm, viewpoint, name: str, spacing_m: float, noise_m: float, seed: int) -> dict:
    started = time.perf_counter()
    cloud = sample_object_cloud(scenario, name, viewpoint, spacing_m, noise_m, np.random.default_rng(seed))
    cloud_s = time.perf_counter() - started
    started = time.perf_counter()
    patches = surface_patches(cloud, viewpoint, rng=np.random.default_rng(seed))
    patches_s = time.perf_counter() - started
    graph = build_euclidean_graph(patches, arm, CollisionScene.from_scenario(scenario), rng=np.random.default_rng(seed))
    started = time.perf_counter()
    samples = patch_ik_samples(graph, arm, 3, np.random.default_rng(seed))
    samples_s = time.perf_counter() - started
    return {"object": name, "points": len(cloud), "candidates": patches.candidate_count, "patches": len(patches),
            "uncovered_points": len(patches.uncovered), "reachable": int(graph.reachable.sum()),
            "edges": len(graph.edges), "rejected_edges": len(graph.rejected_edges),
            "components": [len(c) for c in graph.components], "cloud_s": cloud_s, "patches_s": patches_s,
            "reachability_s": graph.timings_s["reachability_s"], "edges_s": graph.timings_s["edges_s"],
            "graph_s": graph.timings_s["total_s"], "ik_samples_3_per_patch_s": samples_s,
            "ik_samples_3_found": int(sum(len(s) for s in samples.values()))}


def ik_figures(arm, seed: int, repeats: int = 60) -> dict:
    rng = np.random.default_rng(seed)
    targets = [arm.forward(arm.random_configuration(rng)) for _ in range(repeats)]
    figures = {}
    started, solved, solutions = time.perf_counter(), 0, []
    for target in targets:
        q = arm.solve(target, rng)
        solutions.append(q)
        solved += q is not None
    figures["cold_ms"] = (time.perf_counter() - started) / repeats * 1e3
    figures["cold_solved"] = f"{solved}/{repeats}"
    pairs = [(t, q) for t, q in zip(targets, solutions) if q is not None]
    started = time.perf_counter()
    for target, q in pairs:
        arm.solve(target, rng, seed=q + 0.05)
    figures["warm_ms"] = (time.perf_counter() - started) / len(pairs) * 1e3
    # Within the stretched arm's reach (left of the robot, beyond the shoulder pan's limit) but with no solution:
    # IK gives up only after every restart.
    hard = surface_tool_pose([0.3, 0.5, 0.9], [0, 0, 1], [1, 0, 0])
    assert arm.within_reach(hard)
    started = time.perf_counter()
    for _ in range(5):
        arm.solve(hard, rng)
    figures["unreachable_ms"] = (time.perf_counter() - started) / 5 * 1e3
    for count in (1, 3, 100):
        started, found = time.perf_counter(), 0
        for target in targets[:20]:
            found += len(arm.null_space_samples(target, count, rng))
        figures[f"null_space_{count}_ms_per_pose"] = (time.perf_counter() - started) / 20 * 1e3
        figures[f"null_space_{count}_mean_found"] = found / 20
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--spacing", type=float, default=0.01, help="cloud point spacing on the surfaces (m)")
    parser.add_argument("--noise", type=float, default=0.0, help="Gaussian noise added to the cloud (m)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    scenario = find_scenario(DEFAULT_PR2_SCENARIO)
    setup = scenario.pr2
    arm = Pr2RightArm(setup.base_xy_yaw, setup.torso_m)
    viewpoint = arm.head_camera_position(setup.head_pan_tilt)
    rows = [graph_figures(scenario, arm, viewpoint, name, args.spacing, args.noise, args.seed)
            for name in ("chair", "toy_car")]
    print(f"{'object':8} {'points':>6} {'cand.':>6} {'patches':>7} {'reach':>5} {'edges':>5} {'rej.':>5} "
          f"{'comp.':>5} {'largest':>7} {'patch s':>7} {'graph s':>7} {'IK x3 s':>7}")
    for r in rows:
        print(f"{r['object']:8} {r['points']:6d} {r['candidates']:6d} {r['patches']:7d} {r['reachable']:5d} "
              f"{r['edges']:5d} {r['rejected_edges']:5d} {len(r['components']):5d} "
              f"{(r['components'] or [0])[0]:7d} {r['patches_s']:7.2f} {r['graph_s']:7.2f} "
              f"{r['ik_samples_3_per_patch_s']:7.2f}")
    ik = ik_figures(arm, args.seed)
    print("\nIK of the sponge pose (per call):")
    for key, value in ik.items():
        print(f"  {key:30} {value if isinstance(value, str) else f'{value:.3f}'}")
    path = write_result("coverage_graph", {"graph": rows, "ik": ik, "seed": args.seed, "spacing_m": args.spacing,
                                           "noise_m": args.noise, "machine": machine(),
                                           "versions": versions("pin", "coal", "numpy", "scipy", "open3d",
                                                                "pybullet")})
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()

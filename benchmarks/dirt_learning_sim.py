"""Learning the apartment's dirt map in the simulator (thesis Sec. 6.3.1, issue 14): full-coverage traversals on the
real localiser, simulated time advanced between them, then the learned rates against the scenario's true ones.

One run of the real executables (config/graphs/main_cleaning.yaml's nodes): sim (odometry noise on, p_clean 1.0),
localizer, path_follower on the localiser's estimate, cleaning_planner (full coverage of the whole floor) and
cleaning_days (the traversals, then one bounded-dirt run). Two dirt maps learn from the same readings: `dirt_map` on
the localiser's particles (with localisation uncertainty) and `dirt_map_truth` on the simulator's ground-truth pose
(without). Per region (living room, kitchen, entrance): the mean learned rate, its mean absolute error against the
true rate, and the rank correlation (Spearman) of learned and true rates over the cells with a sample; a heat map of
both maps beside the truth.

    .venv/bin/python benchmarks/dirt_learning_sim.py [--traversals 10] [--day-s 1200] [--seed 3] [--rtf 4]

Results: results/benchmarks/dirt_learning_sim/{dirt_learning_sim.json, dirt_learning_sim.png, the two maps}.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from common import machine, versions, write_result  # noqa: E402

from cleanbot_dirt.plots import draw_dirt_map  # noqa: E402
from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap  # noqa: E402
from cleanbot_models.scenario import find_scenario  # noqa: E402
from cleanbot_tools.files import save_figure_png  # noqa: E402

CONFIG = ROOT / "config"
OUT = ROOT / "results" / "benchmarks" / "dirt_learning_sim"


def _replaced(text: str, old: str, new: str, count: int = -1) -> str:
    if old not in text:
        raise SystemExit(f"config/graphs/main_cleaning.yaml has no '{old}' any more: update this benchmark")
    return text.replace(old, new, count)


def _graph(args, out: Path) -> str:
    """main_cleaning.yaml over the whole floor for --traversals days, plus a second dirt map on the ground truth."""
    text = (CONFIG / "graphs" / "main_cleaning.yaml").read_text()
    for old, new in (("../", f"{CONFIG}/"), ("real_time_factor: 4.0", f"real_time_factor: {args.rtf}"),
                     ("seed: 2,", f"seed: {args.seed},"), ("learning_days: 3", f"learning_days: {args.traversals}"),
                     ("day_s: 1200.0", f"day_s: {args.day_s}, drive_timeout_s: 7200.0"),
                     ("coverage_regions: [4.3, 0.3, 7.9, 2.95]", "coverage_regions: [0.0, 0.0, 0.0, 0.0]"),
                     ("output_dir: results/main", f"output_dir: {out}"),
                     ("pose_source: particles}]", f"pose_source: particles, map_file: {out}/particles.npz}}]"),
                     ("day_s: ", "end_traversal_services: [/dirt_map/end_traversal, /dirt_map_truth/end_traversal], "
                                 "day_s: ")):
        text = _replaced(text, old, new, 1 if old == "day_s: " else -1)
    text += f"""  - name: dirt_map_truth
    package: cleanbot_dirt
    executable: dirt_map
    parameters: [{CONFIG}/dirt_map.yaml, {{use_sim_time: true, map_file: {out}/truth.npz}}]
    remappings: {{pose: /ground_truth/pose, dirt_map: /dirt_map_truth, dirt_map/grid: /dirt_map_truth/grid}}
"""
    path = out / "graph.yaml"
    path.write_text(text)
    return str(path)


def _true_rates(grid) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The scenario's intensity per dirt cell (per hour) and each region's cells."""
    scenario = find_scenario("apartment")
    xs, ys = grid.cell_centres()
    rate = np.full(grid.shape, scenario.dirt_base_rate_per_h)
    regions = {}
    for region in scenario.dirt_regions:
        inside = ((xs >= region.min_xy[0]) & (xs < region.max_xy[0]) & (ys >= region.min_xy[1])
                  & (ys < region.max_xy[1]))   # as the simulator's DirtWorld.from_scenario
        rate[inside] = region.rate_per_h
        regions[region.name] = inside
    regions = {"living room etc.": ~np.logical_or.reduce(list(regions.values())), **regions}
    return rate, regions


def _scores(dirt_map: PoissonDirtMap, true_rate: np.ndarray, regions: dict) -> dict:
    learned = dirt_map.rate_per_s() * 3600.0
    sampled = dirt_map.sample_count > 0
    rows = {}
    for name, inside in regions.items():
        cells = inside & sampled
        rows[name] = {"cells_with_samples": int(cells.sum()), "true_rate_per_h": float(np.mean(true_rate[inside])),
                      "mean_learned_per_h": float(learned[cells].mean()) if cells.any() else None,
                      "mean_abs_error_per_h": float(np.abs(learned[cells] - true_rate[cells]).mean())
                      if cells.any() else None}
    rho = stats.spearmanr(learned[sampled], true_rate[sampled])
    return {"regions": rows, "spearman_rho": float(rho.statistic), "cells_with_samples": int(sampled.sum()),
            "mean_samples_per_cell": float(dirt_map.sample_count[sampled].mean())}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--traversals", type=int, default=10)
    parser.add_argument("--day-s", type=float, default=1200.0, help="simulated time between traversals (s)")
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--rtf", type=float, default=4.0, help="the simulator's real-time factor")
    parser.add_argument("--timeout", type=float, default=3600.0, help="wall-clock limit of the run (s)")
    args = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    for name in ("particles.npz", "truth.npz"):
        (OUT / name).unlink(missing_ok=True)
    graph = _graph(args, OUT)
    began = time.monotonic()
    # The run takes tens of minutes: cleaning_days' lines (one per traversal) are shown as they come.
    log_lines = []
    with subprocess.Popen([str(ROOT / "cleanbot"), "launch", graph, "--timeout", str(args.timeout)],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) as launch:
        for line in launch.stdout:
            log_lines.append(line)
            if "[cleaning_days]" in line or "[launch]" in line:
                print(f"[{time.monotonic() - began:6.0f} s] {line.rstrip()[:200]}", flush=True)
    wall_s = time.monotonic() - began
    (OUT / "launch.log").write_text("".join(log_lines))
    if launch.returncode != 0:
        print("".join(log_lines)[-6000:])
        print(f"the run failed (status {launch.returncode}); log: {OUT / 'launch.log'}")
        return 1
    maps = {"with localisation uncertainty (particles)": PoissonDirtMap.load(OUT / "particles.npz"),
            "without (ground-truth pose)": PoissonDirtMap.load(OUT / "truth.npz")}
    grid = next(iter(maps.values())).grid
    true_rate, regions = _true_rates(grid)
    scores = {name: _scores(m, true_rate, regions) for name, m in maps.items()}
    cycle = json.loads((OUT / "cleaning_days.json").read_text())

    figure = Figure(figsize=(16.5, 4.6))
    axes = figure.subplots(1, 3)
    vmax = float(true_rate.max()) * 1.3
    draw_dirt_map(axes[0], grid, true_rate, title="true rate (particles/h)", vmax=vmax)
    for panel, (name, dirt_map) in zip(axes[1:], maps.items()):
        learned = np.where(dirt_map.sample_count > 0, dirt_map.rate_per_s() * 3600.0, np.nan)
        image = draw_dirt_map(panel, grid, learned, vmax=vmax,
                              title=f"learned, {name}: rho {scores[name]['spearman_rho']:.2f}")
    figure.colorbar(image, ax=list(axes), label="rate (particles/h)")
    png = save_figure_png(figure, OUT / "dirt_learning_sim.png")

    result = {"machine": machine(), "versions": versions("numpy", "scipy"), "seed": args.seed,
              "traversals": args.traversals, "day_s": args.day_s, "real_time_factor": args.rtf, "wall_s": wall_s,
              "scores": scores, "cleaning": {k: cycle[k] for k in cycle if k != "learning_days"},
              "traversal_lengths_m": [d["length_m"] for d in cycle["learning_days"]], "png": str(png)}
    write_result("dirt_learning_sim/dirt_learning_sim", result)
    for name, score in scores.items():
        print(f"{name}: Spearman rho {score['spearman_rho']:.3f}, {score['cells_with_samples']} cells sampled")
        for region, row in score["regions"].items():
            learned, error = row["mean_learned_per_h"] or 0.0, row["mean_abs_error_per_h"] or 0.0
            print(f"  {region:18s} true {row['true_rate_per_h']:5.1f}/h  learned {learned:5.2f}/h"
                  f"  mean |error| {error:5.2f}/h  ({row['cells_with_samples']} cells)")
    print(f"wall {wall_s:.0f} s; {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

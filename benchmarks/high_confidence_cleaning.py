"""Thesis Table 7.1 in the simulator: cleaning with a guarantee against the baselines (ch. 7; cleaning_episodes).

    .venv/bin/python benchmarks/high_confidence_cleaning.py [--runs 10] [--cells 25] [--p-clean 0.8 0.9]
        [--particles 500] [--workers 2] [--seed 0] [--out results/benchmarks/high_confidence_cleaning]

A run: the apartment with a clean floor (scenario apartment_spots), `cells` dirty cells chosen at random among the
cells the robot can reach, lambda_0 cycling through 10, 15, 20, 25 (the thesis's Table 7.1 set-up), the true dirt a
Poisson draw of lambda_0, d_max 5, 1 - delta 99 %, K particles, odometry noise alpha 0.02. The same run (cells, true
dirt, seed) for every strategy: replanning (ours), no replanning (the ch. 6 bounded-dirt plan once), systematic
(boustrophedon, 0.025 m lane overlap), random bounce and the Roomba-like behaviour, both stopped at the time ours
took in that run (as Table 7.1 does). Success: every cell's ground-truth dirt <= d_max at the end; also the thesis's
99 %-quantile reading of the belief (replanning and no replanning, the strategies with a filter) and the histogram
of the dirt left (Fig. 7.4). p_clean is not given in the thesis: the table is made for each --p-clean.
Writes <out>/table_7_1.json and table_7_1.png (the success, distance and time per strategy beside the thesis's).

    .venv/bin/python benchmarks/high_confidence_cleaning.py --learned results/main/cleaning_days.npz
        [--area 4.3 0.3 7.9 2.95] [--p-clean 0.8] [--out results/main]

The main job's last step: one high-confidence cleaning on the map the robot learned (cleaning_days.npz: the prior
d_0 is the learned expected dirt on the cells of the area that the learning traversals cleaned; the floor there is
a Poisson draw of d_0, as Table 7.1 draws lambda_0: the ch. 7 guarantee holds for the prior it is given; the rest of
the floor is left clean), replanning against the systematic sweep of that area; prints success, distance, time and
replans of both and writes <out>/high_confidence.json. --true-floor starts from the simulator's true floor of that
moment instead: there the learned map is wrong along the kitchen cabinets (cells the learning lanes swept only in
part are believed clean, d_0 about 0, while 50-70 specks lie there), and neither strategy cleans them.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cleaning_episodes import EpisodeSetup, floor_planner, run_episode  # noqa: E402
from common import machine, versions  # noqa: E402
from sweeps import run_sweep  # noqa: E402

from cleanbot_models.grid import GridGeometry  # noqa: E402
from cleanbot_models.scenario import find_scenario  # noqa: E402
from cleanbot_tools.files import atomic_write, save_figure_png  # noqa: E402

STRATEGIES = ("replanning", "no_replanning", "systematic", "random_bounce", "roomba")
LAMBDAS = (10.0, 15.0, 20.0, 25.0)
# Table 7.1 of the thesis: successes of 10, distance (m), time (s), path-changing replans per run
THESIS = {"replanning": (10, 20.54, 321.54, 22.7), "no_replanning": (4, 10.98, None, None),
          "systematic": (6, 81.12, 891.85, None), "roomba": (0, None, None, None)}


def reachable_cells(scenario_name: str) -> list[tuple[int, int]]:
    """The dirt-grid cells the planner can clean from the dock (the candidates for dirty cells)."""
    scenario = find_scenario(scenario_name)
    dirt = GridGeometry.covering(*scenario.floor_min, *scenario.floor_max, scenario.dirt_cell_size_m)
    *_, planner = floor_planner(scenario, dirt, scenario.dock)
    cells = [(r, c) for r in range(dirt.height) for c in range(dirt.width)]
    return planner.reachable(cells)[0]


def one_run(task: dict, rng: np.random.Generator) -> dict:
    """Every strategy on one run's cells and seed; the bounce strategies get ours' time."""
    candidates = task["candidates"]
    chosen = rng.choice(len(candidates), task["cells"], replace=False)
    spots = tuple((int(candidates[k][0]), int(candidates[k][1]), LAMBDAS[i % len(LAMBDAS)])
                  for i, k in enumerate(chosen))
    episode_seed = int(rng.integers(2**31 - 1))
    results = {}
    for strategy in STRATEGIES:
        budget_s = results["replanning"]["time_s"] if strategy in ("random_bounce", "roomba") else np.inf
        setup = EpisodeSetup(strategy, spots, p_clean=task["p_clean"], particles=task["particles"],
                             budget_s=budget_s)
        result = run_episode(setup, np.random.default_rng(episode_seed))
        results[strategy] = {k: v for k, v in vars(result).items() if k != "route"}
    return {"p_clean": task["p_clean"], "spots": spots, "results": results}


def summarise(runs: list[dict], d_max: float = 5.0) -> dict:
    """Per strategy: successes over all runs; distance, time and replans averaged over the runs in which ours ended
    by itself (a run that hit max_time_s would put its hour into every mean, and the bounce strategies' budget)."""
    table = {}
    finished = [r for r in runs if r["results"]["replanning"]["finished"]]
    for strategy in STRATEGIES:
        rows = [r["results"][strategy] for r in runs]
        ended = [r["results"][strategy] for r in finished] or rows
        table[strategy] = {
            "success": int(sum(r["success"] for r in rows)), "runs": len(rows),
            "success_in_finished_runs": int(sum(r["success"] for r in ended)), "finished_runs": len(finished),
            "quantile_success": int(sum(r["quantile_ok"] for r in rows)) if strategy in ("replanning",
                                                                                         "no_replanning") else None,
            "cells_above_d_max": float(np.mean([sum(v > d_max for v in r["dirt_left"]) for r in rows])),
            "distance_m": float(np.mean([r["distance_m"] for r in ended])),
            "time_s": float(np.mean([r["time_s"] for r in ended])),
            "path_changes": float(np.mean([r["path_changes"] for r in ended])),
            "finished": int(sum(r["finished"] for r in rows)),
            "dirt_left_histogram": np.bincount(np.concatenate([np.asarray(r["dirt_left"], int) for r in rows]),
                                               minlength=int(d_max) + 2).tolist(),
            "mean_pose_error_m": float(np.nanmean([r["mean_pose_error_m"] for r in rows]))
            if any(np.isfinite(r["mean_pose_error_m"]) for r in rows) else None}
    return table


def _report(tables: dict, runs: int) -> None:
    for p, table in tables.items():
        print(f"p_clean {p}: strategy | successes of {runs} (99 % quantile reading; in the runs ours finished) | "
              "cells above d_max per run | distance m | time s | path changes (means over the runs ours finished)")
        for strategy in STRATEGIES:
            row = table[strategy]
            print(f"  {strategy:14s} {row['success']:3d} ({row['quantile_success']}; {row['success_in_finished_runs']}"
                  f"/{row['finished_runs']}) {row['cells_above_d_max']:5.1f} {row['distance_m']:8.1f} "
                  f"{row['time_s']:8.1f} {row['path_changes']:6.1f}   thesis: {THESIS.get(strategy)}")


def plot(tables: dict, path: Path, d_max: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure, axes = plt.subplots(1, 3 + len(tables), figsize=(5 * (3 + len(tables)), 4.2))
    width = 0.8 / len(tables)
    x = np.arange(len(STRATEGIES))
    for k, (p_clean, table) in enumerate(sorted(tables.items())):
        for ax, key, label in zip(axes[:3], ("success", "distance_m", "time_s"),
                                  ("successes", "distance (m)", "time (s)")):
            ax.bar(x + k * width, [table[s][key] for s in STRATEGIES], width, label=f"p_clean {p_clean}")
            ax.set_xticks(x + width * (len(tables) - 1) / 2, [s.replace("_", "\n") for s in STRATEGIES])
            ax.set_ylabel(label)
    for ax, index in zip(axes[:3], range(3)):
        thesis = [THESIS.get(s, (None,) * 4)[index] for s in STRATEGIES]
        ax.scatter([xi + width * (len(tables) - 1) / 2 for xi, t in zip(x, thesis) if t is not None],
                   [t for t in thesis if t is not None], color="k", marker="_", s=400, label="thesis")
    axes[0].legend()
    for ax, (p_clean, table) in zip(axes[3:], sorted(tables.items())):
        for strategy in STRATEGIES:
            histogram = np.asarray(table[strategy]["dirt_left_histogram"], float)
            ax.plot(np.arange(len(histogram)), histogram / max(histogram.sum(), 1), marker="o", label=strategy)
        ax.axvline(d_max, color="k", linestyle=":")
        ax.set_xlim(-0.5, min(30, ax.get_xlim()[1]))
        ax.set_xlabel("true dirt left in a dirty cell (specks)")
        ax.set_ylabel("share of the cells")
        ax.set_title(f"Fig. 7.4-like: p_clean {p_clean}")
        ax.legend(fontsize=7)
    figure.suptitle("Table 7.1 in the simulator: replanning against the baselines")
    figure.tight_layout()
    save_figure_png(figure, path, dpi=90)


def on_learned_map(path: Path, area, p_clean: float, particles: int, seed: int, out: Path,
                   true_floor: bool = False) -> int:
    with np.load(path) as saved:
        grid = GridGeometry(float(saved["resolution_m"]), int(saved["width"]), int(saved["height"]),
                            float(saved["origin_x_m"]), float(saved["origin_y_m"]))
        if "true_dirt_at_planning" not in saved:
            raise SystemExit(f"{path} has no true dirt (it was not made on the simulator)")
        prior, truth = saved["learned_expected_dirt"], np.rint(saved["true_dirt_at_planning"]).astype(np.int64)
        seen = saved["learned_seen"] if "learned_seen" in saved else np.ones(grid.shape, bool)
    x, y = grid.cell_centres()
    inside = (x >= area[0]) & (x <= area[2]) & (y >= area[1]) & (y <= area[3]) & seen
    prior = np.where(inside, prior, 0.0)
    if true_floor:
        truth, floor = np.where(inside, truth, 0), "the simulator's true floor"
    else:   # the floor the learned map describes: a Poisson draw of its expected dirt (Table 7.1 draws lambda_0)
        truth, floor = np.where(inside, np.random.default_rng(seed).poisson(prior), 0), "drawn from the learned map"
    print(f"learned map {path}: {int(inside.sum())} cells in the area that the learning cleaned; floor {floor}: "
          f"{int(truth.sum())} specks (max {int(truth.max())}), {int((truth > 5).sum())} cells above d_max 5; "
          f"p_clean {p_clean}, K {particles}")
    rows = {}
    for strategy in ("replanning", "systematic"):
        began = time.perf_counter()
        setup = EpisodeSetup(strategy, (), p_clean=p_clean, particles=particles, scenario="apartment_spots",
                             truth=truth, prior=prior, coverage_area=tuple(area))
        result = run_episode(setup, np.random.default_rng(seed))
        rows[strategy] = {k: v for k, v in vars(result).items() if k not in ("route", "dirt_left", "belief_left")}
        print(f"  {strategy:11s} {result.above_d_max} cells above d_max at the end (highest true dirt left "
              f"{result.max_dirt_left_anywhere}; {result.unreachable_above_d_max} more the robot cannot reach), "
              f"{result.distance_m:.1f} m, {result.time_s:.0f} s, {result.path_changes} path-changing replans "
              f"({time.perf_counter() - began:.0f} s wall)", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(out / "high_confidence.json", "w") as handle:
        json.dump({"machine": machine(), "learned_map": str(path), "floor": floor, "area": list(area),
                   "p_clean": p_clean, "particles": particles, "seed": seed, "d_max": 5.0, "confidence": 0.99,
                   "results": rows},
                  handle, indent=1, default=float)
    print(f"wrote {out / 'high_confidence.json'}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--cells", type=int, default=25)
    parser.add_argument("--p-clean", type=float, nargs="+", default=[0.8, 0.9])
    parser.add_argument("--particles", type=int, default=500)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenario", default="apartment_spots")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--learned", type=Path, help="cleaning_days.npz: one run on the learned map (see above)")
    parser.add_argument("--true-floor", action="store_true", help="with --learned: the simulator's true floor "
                        "instead of a draw from the learned map")
    parser.add_argument("--area", type=float, nargs=4, default=[4.3, 0.3, 7.9, 2.95],
                        metavar=("MIN_X", "MIN_Y", "MAX_X", "MAX_Y"), help="the learned area (the main job's)")
    parser.add_argument("--summarise", type=Path, help="a table_7_1.json: its table and plot again from its episodes")
    args = parser.parse_args(argv)
    if args.summarise is not None:
        payload = json.loads(args.summarise.read_text())
        runs = payload["episodes"]
        p_cleans = sorted({r["p_clean"] for r in runs})
        tables = {p: summarise([r for r in runs if r["p_clean"] == p]) for p in p_cleans}
        payload["tables"] = {str(p): t for p, t in tables.items()}
        _report(tables, payload["runs"])
        plot(tables, args.summarise.with_suffix(".png"), 5.0)
        with atomic_write(args.summarise, "w") as handle:
            json.dump(payload, handle, indent=1, default=float)
        return 0
    if args.learned is not None:
        return on_learned_map(args.learned, args.area, args.p_clean[0], args.particles, args.seed,
                              args.out or Path("results/main"), args.true_floor)
    args.out = args.out or Path("results/benchmarks/high_confidence_cleaning")
    began = time.perf_counter()
    candidates = reachable_cells(args.scenario)
    tasks = [{"p_clean": p, "cells": args.cells, "particles": args.particles, "candidates": candidates}
             for p in args.p_clean for _ in range(args.runs)]
    runs = run_sweep(one_run, tasks, workers=args.workers, seed=args.seed, chunk_size=1, description="runs")
    tables = {p: summarise([r for r in runs if r["p_clean"] == p]) for p in args.p_clean}
    _report(tables, args.runs)
    args.out.mkdir(parents=True, exist_ok=True)
    plot(tables, args.out / "table_7_1.png", 5.0)
    payload = {"machine": machine(), "versions": versions("numpy", "scipy", "pybullet", "elkai"),
               "seed": args.seed, "runs": args.runs, "cells": args.cells, "particles": args.particles,
               "scenario": args.scenario, "wall_s": time.perf_counter() - began, "thesis": THESIS,
               "tables": {str(p): t for p, t in tables.items()},
               "episodes": [{"p_clean": r["p_clean"], "spots": r["spots"], "results": r["results"]} for r in runs]}
    with atomic_write(args.out / "table_7_1.json", "w") as handle:
        json.dump(payload, handle, indent=1, default=float)
    print(f"wrote {args.out / 'table_7_1.json'} and table_7_1.png in {time.perf_counter() - began:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

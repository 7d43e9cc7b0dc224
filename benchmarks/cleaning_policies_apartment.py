"""Benchmark: the six cleaning runs of thesis Fig. 6.3 (Sec. 6.3.2) planned on a learned dirt map of the apartment.

    .venv/bin/python benchmarks/cleaning_policies_apartment.py [--dirt-map FILE] [--cycle-min 20] [--traversals 10]
        [--d-max 9 14] [--tau 120 240] [--rectangle 0.4 4.4 1.8 5.2] [--weight 3] [--incremental-cap-s 120]
        [--seed 0] [--out results/benchmarks/cleaning_policies_apartment]

The planner core as the cleaning_planner node runs it with its defaults (config/cleaning_planner.yaml): the
apartment's occupancy grid at 0.05 m (cleanbot_sim.occupancy, what the simulator publishes) coarsened to the 0.10 m
roadmap (floor_paths.coarsened_occupancy), inflated by the robot radius 0.17 m; CleaningTourPlanner at 0.3 m/s,
reach 0.08 m, 10 LKH trials per plan and 3 per search tour, seed 0; plan_cleaning with CleaningRequest
(confidence 0.95, bounded-time search 'bisection'). The dock is the scenario's (config/scenarios/apartment.yaml,
(0.3, 1.0)); on this roadmap that point falls in an inflated cell (0.3 / 0.1 rounds down to the cell 0.15 m
from the wall's cells, less than the radius), so it is snapped to the nearest free place within one roadmap cell,
as the cleaning_planner node does.

The dirt map: --dirt-map FILE, a PoissonDirtMap .npz as the dirt_map node saves it ("learned in the simulator
from FILE"); or, without one, a map learned by the estimator core from sampled counts: --traversals full
traversals of every cell the robot can clean, one cleaning cycle (--cycle-min) apart, each taken at one instant
t_k = k x cycle (a traversal is short against a cycle), each cell's count drawn from Poisson(lambda x interval)
with the scenario's true intensities (the simulator's DirtWorld.from_scenario: base_rate_per_h, the regions'
rate_per_h replacing it inside them), fed one reading per cell through PoissonDirtMap.observe and end_traversal as
the dirt_map node does. The first traversal only starts the cells' clocks (its counts are of the scenario's
initial_pollution_h and are no sample), so T traversals give T - 1 samples of Eq. 6.6. The runs are planned for
the first cycle after learning, as in the thesis: "now" is one cycle after the last traversal, so the expected
dirt is lambda_hat per cycle (with a file: one --cycle-min after the map's latest reading, Eq. 6.3 per cell).

Panels: (a), (b) bounded dirt at d_max (--d-max); (c) as (b) with --weight (300 %) in --rectangle (default: the
living room in front of the sofa, x 0.4-1.8 m, y 4.4-5.2 m, where the base rate is low); (d), (e) bounded time at
the two --tau budgets (s; 120 s and 240 s, 36 m and 72 m at 0.3 m/s: the dock is at the living room's west wall,
about 6 m from the kitchen and the hall, so a run under about 45 s reaches no dirty cell and the default budgets
take a part of the about 1100 dirty cells, whose tour (panel a) takes about 350 s); (f) as (e) with the rectangle.
Each is planned on a fresh CleaningTourPlanner (no cached shortest paths, no warm start from another panel), so
every time is a cold one; the roadmap is built once.
Checked: the caption's claim that cells of lambda_hat <= 5 (per cycle) stay out at d_max 9 and <= 9 at 14 (the
exact break-even lambda, the smallest chosen and largest unchosen lambda_hat); panel (d) again with the thesis's
'incremental' search (a tour per added cell), capped at --incremental-cap-s, against 'bisection'. Target: every
panel planned in under 2 s (the thesis: about 1 s to about 4 min): the wall time plan_cleaning reports and, since
the machine may be shared, the process's CPU time over the same call (near what an unloaded core takes; the
planner runs on one thread). Writes <out>/cleaning_policies_apartment.json
and <out>/fig_6_3_apartment.png.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

OUT = Path(__file__).resolve().parents[1] / "results" / "benchmarks" / "cleaning_policies_apartment"
SCENARIO = "apartment"
MAP_RESOLUTION_M = 0.05                 # config/sim.yaml map_resolution_m
# config/cleaning_planner.yaml
PLANNER = dict(robot_radius_m=0.17, roadmap_resolution_m=0.10, speed_m_s=0.3, reach_m=0.08, max_trials=10,
               search_trials=3, seed=0, bounded_time_search="bisection", cleaning_width_m=0.30, lane_overlap_m=0.025)
CONFIDENCE = 0.95
TARGET_S = 2.0
CAPTION = {9.0: 5.0, 14.0: 9.0}         # Fig. 6.3's caption: d_max -> the lambda_hat that stays below it
PANEL_LETTERS = "abcdef"


class SearchCapped(Exception):
    """The bounded-time search ran past its time cap."""


def _timed_planner_class():
    from cleanbot_dirt.cleaning_tours import CleaningTourPlanner

    class CountingPlanner(CleaningTourPlanner):
        """The node's planner, timing its shortest paths and tours, counting the bounded-time search's tours and
        stopping that search at a deadline."""

        def __init__(self, *args, deadline_s: float | None = None, **kwargs):
            self.search_tours, self.deadline_s, self.longest_under = 0, deadline_s, (0, 0.0)
            self.tau_max_s = math.inf
            self.dijkstra_s = self.tours_s = self.search_s = 0.0
            self.tours = 0
            super().__init__(*args, **kwargs)
            self.dijkstra_s = 0.0      # the dock's row, built with the planner, is not the plan's

        def _prepare(self, nodes) -> None:
            begin = time.perf_counter()
            super()._prepare(nodes)
            self.dijkstra_s += time.perf_counter() - begin

        def tour(self, cells, max_trials=None):
            begin = time.perf_counter()
            result = super().tour(cells, max_trials)
            self.tours_s += time.perf_counter() - begin
            self.tours += 1
            return result

        def duration_s(self, cells) -> float:
            if self.deadline_s is not None and time.perf_counter() > self.deadline_s:
                raise SearchCapped()
            begin = time.perf_counter()
            self.search_tours += 1
            duration = super().duration_s(cells)
            self.search_s += time.perf_counter() - begin
            if duration < self.tau_max_s:
                self.longest_under = max(self.longest_under, (len(cells), duration))
            return duration

    return CountingPlanner


# ---- the dirt map ----------------------------------------------------------------------------------------------

def learn_from_sampled_counts(true_rate_per_s: np.ndarray, grid, cleaned: np.ndarray, cycle_s: float,
                              traversals: int, initial_pollution_s: float, rng: np.random.Generator):
    """A PoissonDirtMap learned from `traversals` traversals of the cells in `cleaned`, one cycle apart (module
    docstring); returns the map and the time of the last traversal."""
    from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap

    dirt_map = PoissonDirtMap(grid)
    rows, cols = np.nonzero(cleaned)
    for k in range(traversals):
        stamp = k * cycle_s
        interval = initial_pollution_s if k == 0 else cycle_s
        counts = rng.poisson(true_rate_per_s[rows, cols] * interval)
        for row, col, count in zip(rows.tolist(), cols.tolist(), counts.tolist()):
            dirt_map.observe([row], [col], [1.0], float(count), stamp)
        dirt_map.end_traversal()
    return dirt_map, (traversals - 1) * cycle_s


def lambda_break_even(d_max: float, confidence: float) -> float:
    """The largest mean whose Poisson (1 - delta) quantile is still <= d_max: cells up to it stay out."""
    from scipy import optimize, stats

    return float(optimize.brentq(lambda lam: stats.poisson.cdf(math.floor(d_max), lam) - confidence, 1e-9,
                                 10 * d_max + 50))


# ---- one panel -------------------------------------------------------------------------------------------------

def plan_panel(letter: str, request, expected, rate, make_planner) -> dict:
    from cleanbot_dirt.cleaning_plan import plan_cleaning

    begin = time.perf_counter()
    planner = make_planner()
    built = time.perf_counter() - begin
    if request.policy == "bounded_time":
        planner.tau_max_s = request.tau_max_s
    cpu = time.process_time()
    plan = plan_cleaning(request, expected, rate, planner)
    cpu = time.process_time() - cpu
    wall = time.perf_counter() - begin
    tour = plan.tour
    return {"panel": letter, "policy": request.policy, "d_max": request.d_max if request.policy == "bounded_dirt"
            else None, "tau_max_s": request.tau_max_s if request.policy == "bounded_time" else None,
            "weighted": request.weights is not None, "search": request.search if request.policy == "bounded_time"
            else None, "cells": len(tour.cells), "unreachable": len(plan.unreachable), "length_m": tour.length_m,
            "tau_s": tour.duration_s, "tau_thesis_units": tour.length_m, "highest_left": plan.highest_left,
            "planning_time_s": plan.planning_time_s, "planning_cpu_s": cpu, "wall_s_with_fresh_planner": wall,
            "planner_build_s": built,
            "search_tours": planner.search_tours if request.policy == "bounded_time" else 0,
            "tours_solved": planner.tours, "shortest_paths_s": planner.dijkstra_s,
            "tours_s_incl_their_shortest_paths": planner.tours_s, "search_s": planner.search_s,
            "message": plan.message, "_cells": [list(c) for c in tour.cells], "_route": tour.route_xy.tolist()}


def incremental_vs_bisection(request, expected, rate, make_planner, cap_s: float, bisection: dict) -> dict:
    """Panel (d) with the thesis's incremental search, capped at cap_s, against the bisection's result."""
    import dataclasses

    from cleanbot_dirt.cleaning_plan import plan_cleaning

    incremental = dataclasses.replace(request, search="incremental")
    begin, cpu = time.perf_counter(), time.process_time()
    planner = make_planner(deadline_s=begin + cap_s)
    planner.tau_max_s = request.tau_max_s
    try:
        plan = plan_cleaning(incremental, expected, rate, planner)
    except SearchCapped:
        k, duration = planner.longest_under
        return {"capped": True, "cap_s": cap_s, "seconds": time.perf_counter() - begin,
                "cpu_s": time.process_time() - cpu,
                "search_tours": planner.search_tours, "longest_prefix_under_tau": k,
                "its_tau_s": duration, "bisection": _summary(bisection)}
    seconds, cpu = time.perf_counter() - begin, time.process_time() - cpu
    cells = [tuple(c) for c in plan.tour.cells]
    theirs = [tuple(c) for c in bisection["_cells"]]
    return {"capped": False, "cap_s": cap_s, "seconds": seconds, "cpu_s": cpu, "planning_time_s": plan.planning_time_s,
            "search_tours": planner.search_tours, "cells": len(cells), "length_m": plan.tour.length_m,
            "tau_s": plan.tour.duration_s, "highest_left": plan.highest_left,
            "same_cell_set": set(cells) == set(theirs), "only_incremental": len(set(cells) - set(theirs)),
            "only_bisection": len(set(theirs) - set(cells)), "bisection": _summary(bisection)}


def _summary(row: dict) -> dict:
    return {k: v for k, v in row.items() if not k.startswith("_")}


# ---- the figure ------------------------------------------------------------------------------------------------

def plot(path: Path, rows: list[dict], expected: np.ndarray, grid, occupancy, occupancy_grid_geometry, dock,
         rectangle, weight: float, title: str) -> Path:
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from cleanbot_tools.files import save_figure_png

    def extent(g):
        return (g.origin_x_m, g.origin_x_m + g.width * g.resolution_m, g.origin_y_m,
                g.origin_y_m + g.height * g.resolution_m)

    figure = Figure(figsize=(13.0, 7.0), layout="constrained")
    axes = figure.subplots(2, 3)
    vmax = float(np.percentile(expected[expected > 0], 99.9)) if (expected > 0).any() else 1.0
    walls = np.ma.masked_where(occupancy < 65, np.ones(occupancy.shape))
    for panel, row in zip(axes.ravel(), rows):
        image = panel.imshow(expected, origin="lower", extent=extent(grid), cmap="Reds", vmin=0.0, vmax=vmax,
                             interpolation="nearest")
        panel.imshow(walls, origin="lower", extent=extent(occupancy_grid_geometry),
                     cmap=ListedColormap(["0.45"]), interpolation="nearest")
        route = np.asarray(row["_route"])
        panel.plot(route[:, 0], route[:, 1], color="tab:blue", linewidth=0.8)
        if row["_cells"]:
            cells = np.asarray(row["_cells"])
            xs = grid.origin_x_m + (cells[:, 1] + 0.5) * grid.resolution_m
            ys = grid.origin_y_m + (cells[:, 0] + 0.5) * grid.resolution_m
            panel.scatter(xs, ys, s=2.0, color="gold", marker="o", linewidths=0, label="chosen cells")
        panel.plot([dock[0]], [dock[1]], marker="^", color="tab:green", markersize=7, linestyle="none")
        if row["weighted"]:
            x0, y0, x1, y1 = rectangle
            panel.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="tab:purple",
                                      linewidth=1.4, linestyle="--"))
        if row["policy"] == "bounded_dirt":
            what = f"$d_{{max}}$ {row['d_max']:g}"
        else:
            what = f"$\\tau_{{max}}$ {row['tau_max_s']:g} s"
        weighted = f", {100 * weight:.0f} % in the rectangle" if row["weighted"] else ""
        panel.set_title(f"({row['panel']}) {what}{weighted}\n{row['cells']} cells, {row['length_m']:.1f} m, "
                        f"$\\tau$ {row['tau_s']:.0f} s, planned in {row['planning_time_s']:.2f} s",
                        fontsize="small")
        panel.set_xlim(extent(grid)[:2])
        panel.set_ylim(extent(grid)[2:])
        panel.set_aspect("equal")
        panel.tick_params(labelsize="x-small")
    figure.colorbar(image, ax=axes.ravel().tolist(), shrink=0.85,
                    label="expected dirt in the first cycle after learning (lambda_hat per cycle)")
    figure.suptitle(title, fontsize="medium")
    return save_figure_png(figure, path, 110)


# ---- main ------------------------------------------------------------------------------------------------------

def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dirt-map", type=Path, help="a PoissonDirtMap .npz (the dirt_map node's map_file); "
                        "default: learn one from sampled counts")
    parser.add_argument("--cycle-min", type=float, default=20.0, help="one cleaning cycle (minutes)")
    parser.add_argument("--traversals", type=int, default=10, help="learning traversals (the first starts the "
                        "clocks)")
    parser.add_argument("--d-max", type=float, nargs=2, default=[9.0, 14.0], help="panels (a), (b); (c) uses the "
                        "second")
    parser.add_argument("--tau", type=float, nargs=2, default=[120.0, 240.0], help="panels (d), (e) in s; (f) "
                        "uses the second")
    parser.add_argument("--rectangle", type=float, nargs=4, default=[0.4, 4.4, 1.8, 5.2],
                        metavar=("MIN_X", "MIN_Y", "MAX_X", "MAX_Y"), help="the weighted rectangle (m, map frame)")
    parser.add_argument("--weight", type=float, default=3.0, help="its weight (3.0 = 300 %%)")
    parser.add_argument("--incremental-cap-s", type=float, default=120.0)
    parser.add_argument("--seed", type=int, default=0, help="seed of the sampled counts")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    if args.traversals < 2 or args.cycle_min <= 0:
        parser.error("--traversals must be at least 2 and --cycle-min positive")
    from common import machine, versions
    from scipy import stats
    from tqdm import tqdm

    from cleanbot_coverage.tsp import solve_tsp
    from cleanbot_dirt.cleaning_plan import CleaningRequest, WeightedRegion, weights_from_regions
    from cleanbot_dirt.floor_paths import FloorRoadmap, coarsened_occupancy
    from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
    from cleanbot_models.grid import GridGeometry
    from cleanbot_models.scenario import find_scenario
    from cleanbot_sim.dirt_world import DirtWorld
    from cleanbot_sim.occupancy import occupancy_grid
    from cleanbot_tools.files import atomic_write

    cycle_s = 60.0 * args.cycle_min
    scenario = find_scenario(SCENARIO)
    occupancy_geometry, occupancy = occupancy_grid(scenario, MAP_RESOLUTION_M)
    begin = time.perf_counter()
    factor = max(1, round(PLANNER["roadmap_resolution_m"] / occupancy_geometry.resolution_m))
    roadmap = FloorRoadmap(*coarsened_occupancy(occupancy, occupancy_geometry, factor), PLANNER["robot_radius_m"])
    roadmap_s = time.perf_counter() - begin
    dock_given = tuple(scenario.dock[:2])
    # the planner snaps the dock to the roadmap within one cell, as the node does
    dock = tuple(roadmap.node_xy([roadmap.node_at(*dock_given, snap_m=roadmap.geometry.resolution_m)])[0].tolist())
    # LKH's first call loads the library: not part of any panel's time.
    begin = time.perf_counter()
    solve_tsp(np.random.default_rng(0).uniform(1, 10, (30, 30)), closed=True, start=0, max_trials=1)
    warm_up_s = time.perf_counter() - begin

    truth = DirtWorld.from_scenario(scenario, scenario.dirt_p_clean, np.random.default_rng(args.seed))
    true_rate = truth.rate_per_s
    CountingPlanner = _timed_planner_class()

    def planner_on(grid):
        def make(deadline_s=None):
            return CountingPlanner(roadmap, grid, dock, PLANNER["speed_m_s"], PLANNER["reach_m"], None,
                                   PLANNER["max_trials"], PLANNER["search_trials"], PLANNER["seed"],
                                   deadline_s=deadline_s)
        return make

    if args.dirt_map is None:
        grid = truth.grid
        dirt_config = GridGeometry(0.10, 80, 60)      # config/dirt_map.yaml
        assert grid == dirt_config, f"the scenario's dirt grid {grid} is not the dirt_map node's {dirt_config}"
        probe = planner_on(grid)()
        cleaned = np.zeros(grid.shape, bool)
        for cell in probe.reachable([(r, c) for r in range(grid.height) for c in range(grid.width)])[0]:
            cleaned[cell] = True
        begin = time.perf_counter()
        dirt_map, last_s = learn_from_sampled_counts(true_rate, grid, cleaned, cycle_s, args.traversals,
                                                     3600.0 * scenario.initial_pollution_h,
                                                     np.random.default_rng(args.seed))
        learn_s = time.perf_counter() - begin
        now_s, start_s = last_s + cycle_s, 0.0
        source = (f"learned by the estimator core from sampled counts: {args.traversals} traversals "
                  f"({args.traversals - 1} samples), cycle {args.cycle_min:g} min, seed {args.seed}")
    else:
        dirt_map = PoissonDirtMap.load(args.dirt_map)
        grid, learn_s = dirt_map.grid, 0.0
        latest = dirt_map.time_s if np.isfinite(dirt_map.time_s) else float(np.nanmax(dirt_map.last_cleaned_s))
        now_s, start_s = latest + cycle_s, None
        cleaned = np.isfinite(dirt_map.last_cleaned_s)
        source = f"learned in the simulator from {args.dirt_map} (planned {args.cycle_min:g} min after its latest " \
                 "reading)"
    rate = dirt_map.rate_per_s()
    expected = dirt_map.expected_dirt(now_s, start_s)
    lam = rate * cycle_s                       # lambda_hat per cycle
    make_planner = planner_on(grid)
    reachable = np.zeros(grid.shape, bool)
    for cell in make_planner().reachable([(r, c) for r in range(grid.height) for c in range(grid.width)])[0]:
        reachable[cell] = True

    regions = [WeightedRegion(*args.rectangle, args.weight)]
    weights = weights_from_regions(grid, regions)
    x0, y0, x1, y1 = args.rectangle
    xs, ys = grid.cell_centres()
    inside = (xs >= x0) & (xs <= x1) & (ys >= y0) & (ys <= y1)      # as weights_from_regions selects them
    d_a, d_b = args.d_max
    tau_d, tau_e = args.tau
    search = PLANNER["bounded_time_search"]
    requests = [CleaningRequest("bounded_dirt", d_max=d_a, confidence=CONFIDENCE),
                CleaningRequest("bounded_dirt", d_max=d_b, confidence=CONFIDENCE),
                CleaningRequest("bounded_dirt", d_max=d_b, confidence=CONFIDENCE, weights=weights),
                CleaningRequest("bounded_time", tau_max_s=tau_d, search=search),
                CleaningRequest("bounded_time", tau_max_s=tau_e, search=search),
                CleaningRequest("bounded_time", tau_max_s=tau_e, search=search, weights=weights)]
    rows = [plan_panel(letter, request, expected, rate, make_planner)
            for letter, request in tqdm(list(zip(PANEL_LETTERS, requests)), desc="Fig. 6.3 panels",
                                        file=sys.stderr)]
    print("panel (d) with the incremental search ...", file=sys.stderr)
    comparison = incremental_vs_bisection(requests[3], expected, rate, make_planner, args.incremental_cap_s, rows[3])
    full, skipped = make_planner().full_coverage(PLANNER["cleaning_width_m"] - PLANNER["lane_overlap_m"])

    # The caption's claim on panels (a) and (b), on the map's lambda_hat (per cycle) of the reachable cells.
    caption = []
    for row in rows[:2]:
        chosen = np.zeros(grid.shape, bool)
        for r, c in row["_cells"]:
            chosen[r, c] = True
        unchosen = reachable & ~chosen
        claim = CAPTION.get(row["d_max"])
        break_even = lambda_break_even(row["d_max"], CONFIDENCE)
        entry = {"d_max": row["d_max"], "break_even_lambda": break_even, "caption_lambda": claim,
                 "smallest_chosen_lambda_hat": float(lam[chosen].min()) if chosen.any() else None,
                 "largest_unchosen_lambda_hat": float(lam[unchosen].max()) if unchosen.any() else None,
                 "smallest_chosen_expected": float(expected[chosen].min()) if chosen.any() else None,
                 "largest_unchosen_expected": float(expected[unchosen].max()) if unchosen.any() else None}
        if claim is not None:
            entry["chosen_at_or_below_caption_lambda"] = int((chosen & (lam <= claim)).sum())
            entry["claim_holds"] = entry["chosen_at_or_below_caption_lambda"] == 0
            entry["unchosen_between_caption_and_break_even"] = int((unchosen & (lam > claim)).sum())
        caption.append(entry)

    # Where the map's dirt is: true and learned lambda per cycle by region, over the reachable cells.
    names = np.full(grid.shape, "base", dtype=object)
    for region in scenario.dirt_regions:
        names[(xs >= region.min_xy[0]) & (xs < region.max_xy[0]) & (ys >= region.min_xy[1])
              & (ys < region.max_xy[1])] = region.name
    by_region = []
    for name in ["base", *[r.name for r in scenario.dirt_regions]]:
        cells = (names == name) & reachable
        by_region.append({"region": name, "reachable_cells": int(cells.sum()),
                          "true_lambda_per_cycle": float(np.median(true_rate[cells]) * cycle_s) if cells.any()
                          else None,
                          "mean_lambda_hat": float(lam[cells].mean()) if cells.any() else None,
                          "max_lambda_hat": float(lam[cells].max()) if cells.any() else None,
                          "cells_in_panel": {row["panel"]: int(sum(names[r, c] == name for r, c in row["_cells"]))
                                             for row in rows}})

    # The rectangle: what it holds and what weight would have changed (c) and (f).
    in_rect = inside & reachable
    rect_max = float(expected[in_rect].max()) if in_rect.any() else 0.0
    rect_quantile = float(stats.poisson.ppf(CONFIDENCE, rect_max)) if rect_max > 0 else 0.0
    cutoff_e = min((expected[r, c] for r, c in rows[4]["_cells"]), default=float("nan"))
    rectangle = {"min_xy": args.rectangle[:2], "max_xy": args.rectangle[2:], "weight": args.weight,
                 "cells": int(inside.sum()), "reachable_cells": int(in_rect.sum()),
                 "largest_expected": rect_max, "its_quantile": rect_quantile,
                 "largest_weighted_quantile": args.weight * rect_quantile,
                 "weight_needed_for_c": d_b / rect_quantile if rect_quantile > 0 else None,
                 "lowest_expected_taken_in_e": float(cutoff_e),
                 "weight_needed_for_f": float(cutoff_e / rect_max) if rect_max > 0 else None,
                 "cells_in_rectangle": {row["panel"]: int(sum(inside[r, c] for r, c in row["_cells"]))
                                        for row in rows}}

    info = machine()
    print(f"\nFig. 6.3 on '{SCENARIO}': dirt map {source}")
    print(f"grid {grid.width}x{grid.height} at {grid.resolution_m:g} m, {int(reachable.sum())} reachable cells; "
          f"roadmap {roadmap.node_count} free places at {roadmap.geometry.resolution_m:g} m ({roadmap_s:.2f} s); "
          f"dock {dock_given} -> {tuple(round(v, 3) for v in dock)}; full coverage {full.length_m:.1f} m, "
          f"tau {full.duration_s:.0f} s")
    print(f"{'region':9} {'cells':>5} {'true':>6} {'mean^':>6} {'max^':>6}   (lambda per cycle; ^ learned)")
    for entry in by_region:
        print(f"{entry['region']:9} {entry['reachable_cells']:>5} {entry['true_lambda_per_cycle']:>6.2f} "
              f"{entry['mean_lambda_hat']:>6.2f} {entry['max_lambda_hat']:>6.2f}")
    print(f"\n{'panel':5} {'policy':13} {'bound':>7} {'w':>2} {'cells':>5} {'unr.':>4} {'length m':>8} {'tau s':>6} "
          f"{'left':>6} {'plan s':>6} {'cpu s':>6} {'paths':>6} {'tsp':>6} {'+build':>6} {'tours':>5} {'< 2 s':>5}")
    for row in rows:
        bound = f"{row['d_max']:g}" if row["policy"] == "bounded_dirt" else f"{row['tau_max_s']:g} s"
        print(f"({row['panel']})   {row['policy']:13} {bound:>7} {'x' if row['weighted'] else '':>2} {row['cells']:>5} "
              f"{row['unreachable']:>4} {row['length_m']:>8.1f} {row['tau_s']:>6.1f} {row['highest_left']:>6.2f} "
              f"{row['planning_time_s']:>6.2f} {row['planning_cpu_s']:>6.2f} {row['shortest_paths_s']:>6.2f} "
              f"{row['tours_s_incl_their_shortest_paths'] - row['shortest_paths_s']:>6.2f} "
              f"{row['wall_s_with_fresh_planner']:>6.2f} {row['tours_solved']:>5} "
              f"{'yes' if row['planning_time_s'] < TARGET_S else 'NO':>5}")
    print("\ncaption check (lambda_hat per cycle, reachable cells):")
    for entry in caption:
        print(f"  d_max {entry['d_max']:g}: break-even lambda {entry['break_even_lambda']:.3f} (caption "
              f"{entry['caption_lambda']}), smallest chosen {entry['smallest_chosen_lambda_hat']}, largest unchosen "
              f"{entry['largest_unchosen_lambda_hat']}, chosen at <= caption: "
              f"{entry.get('chosen_at_or_below_caption_lambda')}")
    print(f"rectangle {args.rectangle} x{args.weight:g}: {rectangle['reachable_cells']} reachable cells, largest "
          f"expected {rect_max:.3f} (quantile {rect_quantile:g}, weighted {args.weight * rect_quantile:g} vs d_max "
          f"{d_b:g}); in the cells: {rectangle['cells_in_rectangle']}; weight needed: (c) > "
          f"{rectangle['weight_needed_for_c']}, (f) > {rectangle['weight_needed_for_f']}")
    if comparison["capped"]:
        print(f"panel (d) incremental: capped at {args.incremental_cap_s:g} s after {comparison['search_tours']} "
              f"tours (longest prefix under tau: {comparison['longest_prefix_under_tau']} cells); bisection "
              f"{rows[3]['planning_time_s']:.2f} s, {rows[3]['search_tours']} tours")
    else:
        print(f"panel (d) incremental: {comparison['cells']} cells, {comparison['length_m']:.1f} m in "
              f"{comparison['planning_time_s']:.2f} s, CPU {comparison['cpu_s']:.2f} s ({comparison['search_tours']} "
              f"tours); bisection {rows[3]['cells']} cells, {rows[3]['length_m']:.1f} m in "
              f"{rows[3]['planning_time_s']:.2f} s, CPU {rows[3]['planning_cpu_s']:.2f} s "
              f"({rows[3]['search_tours']} tours); same cells: {comparison['same_cell_set']}")
    all_fast = all(row["planning_time_s"] < TARGET_S for row in rows)
    all_fast_cpu = all(row["planning_cpu_s"] < TARGET_S for row in rows)
    print(f"every panel under {TARGET_S:g} s: wall {all_fast}, CPU time {all_fast_cpu}; {info['cpu']}, "
          f"{info['cores']} cores, load "
          f"{', '.join(f'{v:.1f}' for v in os.getloadavg())}")

    payload = {
        "map": {"source": source, "file": str(args.dirt_map) if args.dirt_map else None,
                "from_sampled_counts": args.dirt_map is None, "cycle_min": args.cycle_min,
                "traversals": args.traversals if args.dirt_map is None else None, "learn_s": learn_s,
                "now_s": now_s, "grid": {"resolution_m": grid.resolution_m, "width": grid.width,
                                          "height": grid.height}, "reachable_cells": int(reachable.sum()),
                "by_region": by_region},
        "planner": {**PLANNER, "confidence": CONFIDENCE, "dock_given": dock_given, "dock_used": dock,
                    "roadmap_nodes": roadmap.node_count, "roadmap_s": roadmap_s, "lkh_warm_up_s": warm_up_s,
                    "full_coverage": {"length_m": full.length_m, "tau_s": full.duration_s,
                                      "unreachable_lanes": skipped}},
        "panels": [_summary(row) for row in rows], "caption_check": caption, "rectangle": rectangle,
        "incremental_vs_bisection_on_d": comparison, "target_s": TARGET_S, "all_panels_under_target": all_fast,
        "all_panels_under_target_in_cpu_time": all_fast_cpu,
        "thesis": {"planning_time": "about 1 s (a) to about 4 min (d)", "caption": CAPTION},
        "load_average": os.getloadavg(), "arguments": {**vars(args), "out": str(args.out),
                                                                     "dirt_map": str(args.dirt_map)},
        "seed": args.seed, "machine": info, "versions": versions("numpy", "scipy", "elkai", "matplotlib"),
    }
    path = args.out / "cleaning_policies_apartment.json"
    with atomic_write(path) as handle:
        json.dump(payload, handle, indent=2, default=float)
    figure = plot(args.out / "fig_6_3_apartment.png", rows, expected, grid, occupancy, occupancy_geometry, dock,
                  args.rectangle, args.weight,
                  f"Fig. 6.3 on the apartment; dirt map {source}; {info['cpu']}")
    print(f"wrote {path}\nwrote {figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

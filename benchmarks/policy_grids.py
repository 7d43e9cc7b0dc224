"""Benchmark: the cleaning policies of Sec. 6.2 on obstacle-free grids of about 100 cells (thesis Figs. 6.5, 6.6).

    .venv/bin/python benchmarks/policy_grids.py [--episodes 1000] [--time-episodes N] [--workers 2]
        [--scheduler tcp://host:port] [--seed 0] [--only bounded_dirt|bounded_time] [--shapes 1x100 10x10]
        [--d-max 2 4 ...] [--tau 10 25 ...] [--max-trials 5] [--out results/benchmarks/policy_grids]

The environments of Sec. 6.3.4: 1x100, 2x50, 3x34, 4x25, 5x20, 7x15 and 10x10 cells, 4-connected, no obstacles.
The robot starts at, and returns to, cell (0, 0), a corner (the thesis does not say where it starts). Every episode
samples lambda_c ~ Exponential(mean 3) per cell, independently; the expected dirt of a cycle is lambda_c.
Episode i of a shape draws from the sweep runner's stream i (benchmarks/sweeps.py), and draws lambda first, so
both figures see the same environments; within an episode every d_max (tau_max) sees the same lambda (common random
numbers: the differences between the values of d_max are not blurred by different samples).

Fig. 6.5, bounded dirt: for each d_max, the cells of bounded_dirt_cells(lambda, d_max, confidence 0.95); the tour
from (0, 0) through them and back is solve_tsp over the Manhattan distances; the traversed cells are its length in
moves (a move enters one cell: passed-through cells and the way to and from the start count, as in the thesis).
Full coverage is the same solver's tour through every cell, so the two are counted alike. One-sample t-test of the
traversed cells against full coverage (alternative 'less', 5 %) per shape and d_max.

Fig. 6.6, bounded time: the actual dirt d_c ~ Poisson(lambda_c); bounded_time_cells(lambda, tau_max) with the tour's
length in moves as its duration (one cell per time step); the chosen cells are set to 0, and the ratio is the
highest dirt left over the highest before (0 where no cell held dirt). Also checked: the mean ratio falls with
tau_max in every shape.

Tours: solve_tsp (LKH) with --max-trials trials, warm-started: in Fig. 6.5 from the tour of the next larger d_max
(whose cells are a subset), in Fig. 6.6 from the tour before the last added cell (a cell whose cheapest insertion
costs nothing, or reaches the lower bound below, keeps that tour without a solver call). Every tour is
checked against a lower bound (the bounding box's perimeter, one move per visited cell, and even length: a grid is
bipartite); the share of tours proven optimal that way is reported.

Writes <out>/policy_grids.json, <out>/fig_6_5_bounded_dirt.png and <out>/fig_6_6_bounded_time.png; with --only,
the other figure's part of an existing policy_grids.json is kept (each part records the run that made it).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).parent))
from sweeps import run_sweep, sweep_client  # noqa: E402

from cleanbot_coverage.tsp import solve_tsp  # noqa: E402
from cleanbot_dirt.cleaning_policies import bounded_dirt_cells, bounded_time_cells  # noqa: E402

SHAPES = ((1, 100), (2, 50), (3, 34), (4, 25), (5, 20), (7, 15), (10, 10))
D_MAX_GRID = (2, 4, 6, 8, 10, 12, 14)
TAU_GRID = (10, 25, 50, 75, 100, 150, 200)
START = (0, 0)
MEAN_RATE = 3.0          # mu_e of Sec. 6.3.4
CONFIDENCE = 0.95        # 1 - delta, Sec. 6.3
MAX_TRIALS = 5           # LKH trials per tour: a cold solve with 3n trials beat none of 168 tours (docs/results.md)
ALPHA = 0.05
OUT = Path(__file__).resolve().parents[1] / "results" / "benchmarks" / "policy_grids"


# ---- tours on the grid ---------------------------------------------------------------------------------------

def manhattan_costs(cells: np.ndarray) -> np.ndarray:
    """Shortest-path lengths in moves between cells (rows of (row, col)): on a 4-connected grid without obstacles
    the shortest path between two cells is exactly their Manhattan distance."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    return np.abs(cells[:, None, :] - cells[None, :, :]).sum(axis=2)


def tour_lower_bound(cells: np.ndarray) -> int:
    """A lower bound on a closed walk through the cells (start included), in moves."""
    cells = np.unique(np.asarray(cells, dtype=np.int64).reshape(-1, 2), axis=0)
    if len(cells) < 2:
        return 0
    perimeter = 2 * int((cells.max(axis=0) - cells.min(axis=0)).sum())
    bound = max(perimeter, len(cells))
    return bound + bound % 2        # a closed walk on a bipartite grid has even length


def grid_tour(start, cells, max_trials: int, previous=None) -> tuple[list[tuple[int, int]], int]:
    """The closed tour from `start` through `cells` (the start dropped from them) and back: (cells in visiting
    order, beginning with the start; length in moves). previous: an earlier tour's visiting order, the warm start."""
    start = tuple(start)
    nodes = [start] + [tuple(c) for c in cells if tuple(c) != start]
    if len(nodes) == 1:
        return nodes, 0
    index = {cell: k for k, cell in enumerate(nodes)}
    initial = None if previous is None else [index[tuple(c)] for c in previous if tuple(c) in index]
    tour = solve_tsp(manhattan_costs(nodes), closed=True, start=0, initial_tour=initial, max_trials=max_trials)
    return [nodes[k] for k in tour.order], int(round(tour.cost))


class IncrementalTours:
    """The tour duration for bounded_time_cells: tours through growing lists of cells, each warm-started from the
    tour of the list without its last cell, remembered so that every tau_max of an episode reuses them.

    The new cell goes where its insertion is cheapest; that tour is kept without a solver call when the insertion
    costs nothing (the cell lies on a shortest leg already) or reaches the lower bound (it is optimal); otherwise
    solve_tsp runs, warm-started at it, and where that tour is still above the lower bound (and cold_retry), once
    more without a warm start; the shortest tour is kept."""

    def __init__(self, start, max_trials: int, cold_retry: bool = True):
        self.start = tuple(start)
        self.max_trials = max_trials
        self.cold_retry = cold_retry
        self.tours: dict[tuple, tuple[list, int]] = {(): ([self.start], 0)}
        self.solver_calls = 0

    def __call__(self, cells) -> float:
        return float(self.tour(cells)[1])

    def tour(self, cells) -> tuple[list, int]:
        key = tuple(tuple(c) for c in cells)
        if key in self.tours:
            return self.tours[key]
        before = self.tours.get(key[:-1]) if key else None
        if before is None:
            self.solver_calls += 1
            found = grid_tour(self.start, key, self.max_trials)
        elif key[-1] in before[0]:
            found = before
        else:
            order, length = before
            delta = insertion_cost(order, key[-1])
            inserted = cheapest_insertion(order, key[-1])
            found = (inserted, length + delta)
            bound = tour_lower_bound(inserted)
            if delta > 0 and length + delta > bound:
                self.solver_calls += 1
                solved = grid_tour(self.start, key, self.max_trials, previous=inserted)
                found = solved if solved[1] <= found[1] else found
                if found[1] > bound and self.cold_retry:
                    # Warm-started LKH stays in the warm start's basin (3x34, all cells: 104 for the optimal 102
                    # even with 102 trials); a cold start often gets out.
                    self.solver_calls += 1
                    cold = grid_tour(self.start, key, self.max_trials)
                    found = cold if cold[1] < found[1] else found
        self.tours[key] = found
        return found


def insertion_deltas(order, cell) -> np.ndarray:
    """Extra moves of putting `cell` after each position of the closed tour `order`."""
    visit = np.asarray(order)
    following = np.roll(visit, -1, axis=0)
    cell = np.asarray(cell)
    return np.abs(visit - cell).sum(1) + np.abs(following - cell).sum(1) - np.abs(visit - following).sum(1)


def insertion_cost(order, cell) -> int:
    return int(insertion_deltas(order, cell).min())


def cheapest_insertion(order, cell) -> list:
    best = int(np.argmin(insertion_deltas(order, cell)))
    return list(order[:best + 1]) + [tuple(cell)] + list(order[best + 1:])


def full_coverage(shape, start=START, max_trials: int = MAX_TRIALS) -> dict:
    """The same solver's tour through every cell of the grid, from the start and back."""
    rows, cols = np.divmod(np.arange(shape[0] * shape[1]), shape[1])
    cells = list(zip(rows.tolist(), cols.tolist()))
    order, length = grid_tour(start, cells, max(max_trials, shape[0] * shape[1]))
    return {"moves": length, "lower_bound": tour_lower_bound(cells), "cells": len(cells)}


# ---- episodes (top-level functions: the sweep runner ships them to its workers) ---------------------------------

def sample_rates(shape, rng: np.random.Generator, mean_rate: float = MEAN_RATE) -> np.ndarray:
    """lambda_c ~ Exponential(mean mu_e), independently per cell (Sec. 6.3.4)."""
    return rng.exponential(mean_rate, size=tuple(shape))


def bounded_dirt_tasks(shapes, d_max_grid, episodes: int, start=START, max_trials: int = MAX_TRIALS,
                       confidence: float = CONFIDENCE) -> list[dict]:
    return [{"shape": tuple(shape), "d_max": tuple(d_max_grid), "start": tuple(start), "max_trials": max_trials,
             "confidence": confidence, "episode": e} for shape in shapes for e in range(episodes)]


def bounded_dirt_episode(params: dict, rng: np.random.Generator) -> dict:
    """Fig. 6.5: for every d_max, the chosen cells and the moves of the tour through them."""
    rates = sample_rates(params["shape"], rng)
    traversed, chosen, optimal = {}, {}, {}
    previous = None
    for d_max in sorted(params["d_max"], reverse=True):      # growing cell sets: each warm-starts the next
        cells = bounded_dirt_cells(rates, d_max, confidence=params["confidence"])
        order, length = grid_tour(params["start"], cells, params["max_trials"], previous)
        previous = order
        traversed[d_max], chosen[d_max] = length, len(cells)
        optimal[d_max] = length == tour_lower_bound([params["start"], *cells])
    return {"traversed": [traversed[d] for d in params["d_max"]], "chosen": [chosen[d] for d in params["d_max"]],
            "proven_optimal": [optimal[d] for d in params["d_max"]]}


def bounded_time_tasks(shapes, tau_grid, episodes: int, start=START, max_trials: int = MAX_TRIALS) -> list[dict]:
    return [{"shape": tuple(shape), "tau_max": tuple(tau_grid), "start": tuple(start), "max_trials": max_trials,
             "episode": e} for shape in shapes for e in range(episodes)]


def bounded_time_episode(params: dict, rng: np.random.Generator) -> dict:
    """Fig. 6.6: for every tau_max, the highest actual dirt left after cleaning over the highest before."""
    rates = sample_rates(params["shape"], rng)
    dirt = rng.poisson(rates)
    tours = IncrementalTours(params["start"], params["max_trials"])
    highest = int(dirt.max())
    ratio, chosen, duration, optimal = [], [], [], []
    for tau_max in params["tau_max"]:
        cells, _, _ = bounded_time_cells(rates, float(tau_max), tours)
        left = dirt.copy()
        for row, col in cells:
            left[row, col] = 0
        ratio.append(float(left.max()) / highest if highest > 0 else 0.0)
        chosen.append(len(cells))
        order, moves = tours.tour(cells)
        duration.append(moves)
        optimal.append(moves == tour_lower_bound(order))
    return {"ratio": ratio, "chosen": chosen, "moves": duration, "proven_optimal": optimal,
            "solver_calls": tours.solver_calls, "highest_dirt": highest}


# ---- summaries ---------------------------------------------------------------------------------------------------

def describe(values) -> dict:
    """Mean, the t-interval of the mean (95 %) and the empirical 2.5-97.5 % range of the values."""
    values = np.asarray(values, dtype=float)
    mean = float(values.mean())
    sem = float(values.std(ddof=1) / np.sqrt(len(values))) if len(values) > 1 else float("nan")
    half = float(stats.t.ppf(0.975, len(values) - 1) * sem) if len(values) > 1 else float("nan")
    low, high = np.percentile(values, [2.5, 97.5])
    return {"mean": mean, "mean_ci95": [mean - half, mean + half], "p2_5": float(low), "p97_5": float(high)}


def shape_name(shape) -> str:
    return f"{shape[0]}x{shape[1]}"


def summarise_bounded_dirt(shapes, d_max_grid, tasks, results, coverage) -> list[dict]:
    rows = []
    for shape in shapes:
        mine = [r for t, r in zip(tasks, results) if t["shape"] == tuple(shape)]
        full = coverage[shape_name(shape)]["moves"]
        for k, d_max in enumerate(d_max_grid):
            traversed = np.array([r["traversed"][k] for r in mine], dtype=float)
            if np.ptp(traversed) == 0:
                # A constant sample has no t statistic: it is below full coverage for certain or not at all.
                p_value = 0.0 if traversed[0] < full else 1.0
            else:
                p_value = float(stats.ttest_1samp(traversed, full, alternative="less").pvalue)
            rows.append({"shape": shape_name(shape), "d_max": d_max, "episodes": len(mine), "full_coverage": full,
                         "traversed": describe(traversed), "ratio": describe(traversed / full),
                         "chosen_cells_mean": float(np.mean([r["chosen"][k] for r in mine])),
                         "p_value_less": p_value, "significant": bool(p_value < ALPHA),
                         "proven_optimal_share": float(np.mean([r["proven_optimal"][k] for r in mine]))})
    return rows


def summarise_bounded_time(shapes, tau_grid, tasks, results) -> tuple[list[dict], dict]:
    rows, monotone = [], {}
    for shape in shapes:
        mine = [r for t, r in zip(tasks, results) if t["shape"] == tuple(shape)]
        means = []
        for k, tau_max in enumerate(tau_grid):
            ratio = np.array([r["ratio"][k] for r in mine])
            rows.append({"shape": shape_name(shape), "tau_max": tau_max, "episodes": len(mine),
                         "ratio": describe(ratio), "chosen_cells_mean": float(np.mean([r["chosen"][k] for r in mine])),
                         "moves_mean": float(np.mean([r["moves"][k] for r in mine])),
                         "proven_optimal_share": float(np.mean([r["proven_optimal"][k] for r in mine]))})
            means.append(float(ratio.mean()))
        steps = np.diff(means)
        monotone[shape_name(shape)] = {
            "means": means, "non_increasing": bool((steps <= 0).all()),
            # strictly falling until nothing is left: ties only at a ratio of 0
            "strictly_decreasing_until_zero": bool(all(s < 0 or (a == 0 and s == 0)
                                                       for a, s in zip(means[:-1], steps)))}
    return rows, monotone


# ---- figures -----------------------------------------------------------------------------------------------------

def plot_rows(path: Path, rows, key: str, x_key: str, x_label: str, y_label: str, title: str) -> Path:
    from matplotlib.figure import Figure

    from cleanbot_tools.files import save_figure_png

    figure = Figure(figsize=(7.5, 4.6))
    axes = figure.subplots()
    for shape in dict.fromkeys(r["shape"] for r in rows):
        mine = [r for r in rows if r["shape"] == shape]
        x = np.array([r[x_key] for r in mine], dtype=float)
        mean = np.array([r[key]["mean"] for r in mine])
        low = np.array([r[key]["p2_5"] for r in mine])
        high = np.array([r[key]["p97_5"] for r in mine])
        line, = axes.plot(x, mean, marker="o", markersize=3, linewidth=1.2, label=shape)
        axes.fill_between(x, low, high, color=line.get_color(), alpha=0.12, linewidth=0)
    axes.set_xlabel(x_label)
    axes.set_ylabel(y_label)
    axes.set_title(title, fontsize="medium")
    axes.grid(True, linewidth=0.3)
    axes.legend(fontsize="small", ncol=2)
    figure.tight_layout()
    return save_figure_png(figure, path, 110)


def write_json(path: Path, payload: dict) -> Path:
    from cleanbot_tools.files import atomic_write

    with atomic_write(path) as handle:
        json.dump(payload, handle, indent=2, default=float)
    return path


def parse_shape(text: str) -> tuple[int, int]:
    try:
        rows, cols = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a shape is ROWSxCOLS, e.g. 3x34; got {text!r}") from None
    if rows < 1 or cols < 1:
        raise argparse.ArgumentTypeError(f"a shape needs at least one row and column, got {text!r}")
    return rows, cols


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=1000, help="episodes per shape (and per d_max / tau_max)")
    parser.add_argument("--time-episodes", type=int,
                        help="episodes per shape of Fig. 6.6 where they differ from --episodes (it costs ~10x more)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scheduler", help="a running Dask scheduler, tcp://host:port (default: a local cluster)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", choices=["bounded_dirt", "bounded_time"])
    parser.add_argument("--shapes", type=parse_shape, nargs="+", default=list(SHAPES))
    parser.add_argument("--d-max", type=float, nargs="+", default=list(D_MAX_GRID))
    parser.add_argument("--tau", type=float, nargs="+", default=list(TAU_GRID), help="tau_max in time steps (moves)")
    parser.add_argument("--max-trials", type=int, default=MAX_TRIALS, help="LKH trials per tour")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    time_episodes = args.episodes if args.time_episodes is None else args.time_episodes
    if min(args.episodes, time_episodes) < 2:
        parser.error("episodes must be at least 2 (the t-test and the intervals need a spread)")
    sys.path.insert(0, str(Path(__file__).parent))
    from common import machine, versions

    d_max_grid = [int(d) if float(d).is_integer() else d for d in args.d_max]
    tau_grid = [int(t) if float(t).is_integer() else t for t in args.tau]
    shapes = [tuple(s) for s in args.shapes]
    payload = {"arguments": {**vars(args), "out": str(args.out), "shapes": [shape_name(s) for s in shapes]},
               "start_cell": list(START), "mean_rate": MEAN_RATE, "confidence": CONFIDENCE,
               "machine": machine(), "versions": versions("numpy", "scipy", "elkai", "dask", "distributed")}
    figures = []
    with sweep_client(args.workers, args.scheduler) as client:
        payload["cluster"] = {"workers": len(client.nthreads()), "threads": sum(client.nthreads().values()),
                              "scheduler": args.scheduler or "LocalCluster"}
        if args.only in (None, "bounded_dirt"):
            coverage = {shape_name(s): full_coverage(s, max_trials=args.max_trials) for s in shapes}
            tasks = bounded_dirt_tasks(shapes, d_max_grid, args.episodes, max_trials=args.max_trials)
            begin = time.perf_counter()
            results = run_sweep(bounded_dirt_episode, tasks, client=client, seed=args.seed,
                                description="Fig. 6.5 bounded dirt")
            wall = time.perf_counter() - begin
            rows = summarise_bounded_dirt(shapes, d_max_grid, tasks, results, coverage)
            payload["bounded_dirt"] = {"full_coverage": coverage, "rows": rows, "wall_s": wall,
                                       "episodes_run": len(tasks), "episodes_per_shape": args.episodes}
            print_bounded_dirt(rows, shapes, d_max_grid, coverage, wall)
            figures.append(plot_rows(args.out / "fig_6_5_bounded_dirt.png", rows, "ratio", "d_max", "d_max",
                                     "traversed cells / full coverage",
                                     f"bounded dirt (Fig. 6.5), {args.episodes} episodes, mean and 2.5-97.5 %"))
        if args.only in (None, "bounded_time"):
            tasks = bounded_time_tasks(shapes, tau_grid, time_episodes, max_trials=args.max_trials)
            begin = time.perf_counter()
            results = run_sweep(bounded_time_episode, tasks, client=client, seed=args.seed,
                                description="Fig. 6.6 bounded time")
            wall = time.perf_counter() - begin
            rows, monotone = summarise_bounded_time(shapes, tau_grid, tasks, results)
            payload["bounded_time"] = {"rows": rows, "monotone": monotone, "wall_s": wall, "episodes_run": len(tasks),
                                       "episodes_per_shape": time_episodes,
                                       "solver_calls_mean": float(np.mean([r["solver_calls"] for r in results]))}
            print_bounded_time(rows, shapes, tau_grid, monotone, wall)
            figures.append(plot_rows(args.out / "fig_6_6_bounded_time.png", rows, "ratio", "tau_max",
                                     "tau_max [time steps = moves]", "max dirt after / max dirt before",
                                     f"bounded time (Fig. 6.6), {time_episodes} episodes, mean and 2.5-97.5 %"))
    run = {key: payload[key] for key in ("arguments", "machine", "versions", "cluster")}
    for figure in ("bounded_dirt", "bounded_time"):
        if figure in payload:
            payload[figure]["run"] = run
    path = args.out / "policy_grids.json"
    if args.only and path.exists():
        # One figure rerun: the other stays as its own, earlier run wrote it (with that run's arguments and machine).
        earlier = json.loads(path.read_text())
        other = "bounded_time" if args.only == "bounded_dirt" else "bounded_dirt"
        if other in earlier:
            payload[other] = {**earlier[other], "run": earlier[other].get("run") or
                              {key: earlier.get(key) for key in ("arguments", "machine", "versions", "cluster")}}
    path = write_json(path, payload)
    print("".join(f"wrote {p}\n" for p in (path, *figures)), end="")
    return 0


def print_bounded_dirt(rows, shapes, d_max_grid, coverage, wall_s: float) -> None:
    print(f"\nFig. 6.5 bounded dirt: mean traversed / full coverage (p of t-test 'less'; * below 5 %), {wall_s:.0f} s")
    print(f"{'shape':6} {'full':>4} " + " ".join(f"{'d_max ' + str(d):>15}" for d in d_max_grid))
    for shape in shapes:
        name = shape_name(shape)
        cells = []
        for d in d_max_grid:
            r = next(r for r in rows if r["shape"] == name and r["d_max"] == d)
            cells.append(f"{r['ratio']['mean']:.3f} {r['p_value_less']:.0e}{'*' if r['significant'] else ' '}")
        print(f"{name:6} {coverage[name]['moves']:>4} " + " ".join(f"{c:>15}" for c in cells))


def print_bounded_time(rows, shapes, tau_grid, monotone, wall_s: float) -> None:
    print(f"\nFig. 6.6 bounded time: mean max dirt after / before, {wall_s:.0f} s")
    print(f"{'shape':6} " + " ".join(f"{'tau ' + str(t):>8}" for t in tau_grid) + "  falling")
    for shape in shapes:
        name = shape_name(shape)
        means = [next(r for r in rows if r["shape"] == name and r["tau_max"] == t)["ratio"]["mean"] for t in tau_grid]
        print(f"{name:6} " + " ".join(f"{m:>8.3f}" for m in means)
              + f"  {'yes' if monotone[name]['strictly_decreasing_until_zero'] else 'NO'}")


if __name__ == "__main__":
    raise SystemExit(main())

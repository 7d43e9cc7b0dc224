"""Benchmark: how many cleaning runs the estimate of a cell's dirt rate needs (thesis Sec. 6.3.3, Fig. 6.4).

    .venv/bin/python benchmarks/dirt_learning_convergence.py [--repetitions 10000] [--runs 30] [--rates 3 10 20]
        [--workers 2] [--scheduler tcp://host:port] [--seed 0] [--out results/benchmarks/dirt_learning_convergence]

One cell, cleaning cycles of equal length (one time unit): in every cycle the polluting events z ~ Poisson(lambda)
arrive, the robot cleans the cell and the estimate is updated. The estimator is the project's one,
cleanbot_dirt.poisson_dirt_map.PoissonDirtMap on a 1x1 grid (observe the count, end_traversal): Eq. 6.6, which with
equal intervals is lambda_hat = sum z_i / n. The first cleaning of a cell only starts its clock (its dirt has an
unknown history: z_0 of Sec. 6.1.3), so after run k the estimate holds k - 1 samples; until some dirt was seen the
map gives epsilon (1e-6), as Sec. 6.1.3 sets it.

Runs are counted from 1 and INCLUDE the first, clock-starting run: "run k" = k cleanings = k - 1 samples. Over
--repetitions Monte Carlo repetitions per lambda (through benchmarks/sweeps.py, one seed each), per run: the mean of
|lambda_hat - lambda| and its empirical 2.5-97.5 % range; and the first run whose mean deviation is below 1 (the
thesis: 14 runs for lambda = 20). Writes <out>/dirt_learning_convergence.json and <out>/fig_6_4.png.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from sweeps import run_sweep, sweep_client  # noqa: E402

from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap  # noqa: E402
from cleanbot_models.grid import GridGeometry  # noqa: E402

RATES = (3, 10, 20)
THRESHOLD = 1.0          # the black line of Fig. 6.4: a deviation of one event per cycle
OUT = Path(__file__).resolve().parents[1] / "results" / "benchmarks" / "dirt_learning_convergence"
CELL = GridGeometry(1.0, 1, 1)


def learning_episode(params: dict, rng: np.random.Generator) -> np.ndarray:
    """|lambda_hat - lambda| after each of params['runs'] cleanings of one cell, one cycle apart."""
    rate, runs = float(params["rate"]), int(params["runs"])
    dirt_map = PoissonDirtMap(CELL)
    deviation = np.empty(runs)
    for run in range(runs):
        dirt_map.observe([0], [0], [1.0], float(rng.poisson(rate)), stamp_s=float(run))
        dirt_map.end_traversal()
        deviation[run] = abs(dirt_map.rate_per_s()[0, 0] - rate)
    return deviation


def summarise(rate: float, deviations: np.ndarray) -> dict:
    mean = deviations.mean(axis=0)
    low, high = np.percentile(deviations, [2.5, 97.5], axis=0)
    below = np.nonzero(mean < THRESHOLD)[0]
    first = int(below[0]) + 1 if below.size else None
    return {"rate": rate, "repetitions": len(deviations), "mean_deviation": mean.tolist(), "p2_5": low.tolist(),
            "p97_5": high.tolist(), "first_run_below_threshold": first,
            "samples_at_that_run": None if first is None else first - 1}


def plot(path: Path, rows: list[dict], title: str) -> Path:
    from matplotlib.figure import Figure

    from cleanbot_tools.files import save_figure_png

    figure = Figure(figsize=(4.0 * len(rows), 3.6))
    axes = figure.subplots(1, len(rows), squeeze=False)[0]
    for panel, row in zip(axes, rows):
        runs = np.arange(1, len(row["mean_deviation"]) + 1)
        panel.fill_between(runs, row["p2_5"], row["p97_5"], alpha=0.25, linewidth=0, label="2.5-97.5 %")
        panel.plot(runs, row["mean_deviation"], linewidth=1.4, label="mean")
        panel.axhline(THRESHOLD, color="0.4", linewidth=0.8, linestyle=":")
        if row["first_run_below_threshold"] is not None:
            panel.axvline(row["first_run_below_threshold"], color="black", linewidth=1.0,
                          label=f"run {row['first_run_below_threshold']}: mean < {THRESHOLD:g}")
        panel.set_title(f"lambda = {row['rate']:g}", fontsize="medium")
        panel.set_xlabel("cleaning run (run 1 starts the clock)")
        panel.grid(True, linewidth=0.3)
        panel.legend(fontsize="x-small")
    axes[0].set_ylabel("|lambda_hat - lambda|")
    figure.suptitle(title, fontsize="medium")
    figure.tight_layout()
    return save_figure_png(figure, path, 110)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repetitions", type=int, default=10000, help="Monte Carlo repetitions per lambda")
    parser.add_argument("--runs", type=int, default=30, help="cleaning runs per repetition (run 1 starts the clock)")
    parser.add_argument("--rates", type=float, nargs="+", default=list(RATES))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scheduler", help="a running Dask scheduler, tcp://host:port (default: a local cluster)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    if args.repetitions < 2 or args.runs < 2:
        parser.error("--repetitions and --runs must be at least 2")
    from common import machine, versions

    from cleanbot_tools.files import atomic_write

    tasks = [{"rate": rate, "runs": args.runs} for rate in args.rates for _ in range(args.repetitions)]
    begin = time.perf_counter()
    with sweep_client(args.workers, args.scheduler) as client:
        results = run_sweep(learning_episode, tasks, client=client, seed=args.seed, description="Fig. 6.4 runs")
    wall = time.perf_counter() - begin
    rows = []
    for k, rate in enumerate(args.rates):
        rows.append(summarise(rate, np.array(results[k * args.repetitions:(k + 1) * args.repetitions])))

    print(f"\nFig. 6.4: first run with mean |lambda_hat - lambda| < {THRESHOLD:g} (run 1 starts the clock), "
          f"{args.repetitions} repetitions, seed {args.seed}, {wall:.0f} s")
    print(f"{'lambda':>6} {'run':>4} {'samples':>7}  mean deviation at runs 2, 3, 5, 10, 14, 20")
    for row in rows:
        shown = [row["mean_deviation"][k - 1] for k in (2, 3, 5, 10, 14, 20) if k <= args.runs]
        first = row["first_run_below_threshold"]
        print(f"{row['rate']:>6g} {first if first is not None else '-':>4} "
              f"{row['samples_at_that_run'] if first is not None else '-':>7}  " + " ".join(f"{v:.3f}" for v in shown))
    payload = {"rows": rows, "threshold": THRESHOLD, "runs_count_clock_starting_run": True,
               "counting": "run k = k cleanings of the cell; the first only starts its clock, so run k holds k - 1 "
                           "samples of Eq. 6.6",
               "thesis": {"rate": 20, "runs": 14}, "wall_s": wall, "episodes_run": len(tasks),
               "arguments": {**vars(args), "out": str(args.out)}, "machine": machine(),
               "versions": versions("numpy", "dask", "distributed")}
    path = args.out / "dirt_learning_convergence.json"
    with atomic_write(path) as handle:
        json.dump(payload, handle, indent=2, default=float)
    figure = plot(args.out / "fig_6_4.png", rows,
                  f"Fig. 6.4: {args.repetitions} repetitions per lambda, seed {args.seed}")
    print(f"wrote {path}\nwrote {figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

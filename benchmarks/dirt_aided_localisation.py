"""Benchmark: thesis Fig. 7.7, the localisation error with and without the dirt sensor (Sec. 7.3.3).

    .venv/bin/python benchmarks/dirt_aided_localisation.py [--runs 100] [--cells 25] [--particles 500]
        [--odometry-alpha 0.1] [--workers 2] [--seed 0] [--out results/benchmarks/dirt_aided_localisation]
    .venv/bin/python benchmarks/dirt_aided_localisation.py --summarise <out>/fig_7_7.json

As the thesis: the map and dirt distribution of the Table 7.1 set-up (scenario apartment_spots, --cells dirty cells
with lambda_0 10, 15, 20, 25, drawn once with the seed and the same in every run), 100 runs of the no-replanning
strategy, and in each run two particle filters on the same odometry, scans and dirt readings: the joint filter with
the dirt sensor (Eq. 7.10) and the same filter without it (the range model only). Per filter step, the translational
error between the true pose and each filter's most likely particle (before resampling). The robot is the ch. 7
Roomba: the Xtion-like narrow scan (640 beams over 58 degrees, 4 m, as config/sim_xtion.yaml), odometry noise
alpha1..4 = --odometry-alpha; it follows its route on the true pose, so that both filters see the same drive. Each
run has its own seed (the true dirt, the odometry and scan noise, the filters' draws).

Writes <out>/fig_7_7.json (per run the two error series; the mean error per step; a paired t-test of the per-run
mean errors, and the Wilcoxon signed-rank test and medians, as a few lost runs dominate the means) and fig_7_7.png
(the mean error per step of both filters, and the share of runs per step). The thesis: with the dirt sensor the
error is lower on average (significantly, at 5 %), most where the robot enters dirt.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cleaning_episodes import EpisodeSetup, run_episode  # noqa: E402
from common import machine, versions  # noqa: E402
from high_confidence_cleaning import LAMBDAS, reachable_cells  # noqa: E402
from sweeps import run_sweep  # noqa: E402

from cleanbot_sim.laser import ScanGeometry  # noqa: E402
from cleanbot_tools.files import atomic_write, save_figure_png  # noqa: E402

XTION = ScanGeometry(beams=640, fov_rad=math.radians(58.0), max_range_m=4.0)   # config/sim_xtion.yaml


def one_run(task: dict, rng: np.random.Generator) -> dict:
    setup = EpisodeSetup("no_replanning", task["spots"], p_clean=task["p_clean"], particles=task["particles"],
                         scenario=task["scenario"], odometry_alphas=(task["alpha"],) * 4, scan=XTION,
                         steer_on_truth=True, compare_without_dirt=True)
    result = run_episode(setup, rng)
    return {"with_dirt": result.most_likely_errors, "without_dirt": result.most_likely_errors_without_dirt,
            "distance_m": result.distance_m, "time_s": result.time_s, "wall_s": result.wall_s}


def per_step_means(series: list[list[float]]) -> tuple[np.ndarray, np.ndarray]:
    """The mean over the runs at each step (runs end at different steps), and how many runs reach each step."""
    length = max(len(s) for s in series)
    padded = np.full((len(series), length), np.nan)
    for row, values in enumerate(series):
        padded[row, :len(values)] = values
    return np.nanmean(padded, axis=0), np.isfinite(padded).sum(axis=0)


def summarise(runs: list[dict]) -> dict:
    with_dirt = np.array([np.mean(r["with_dirt"]) for r in runs])
    without = np.array([np.mean(r["without_dirt"]) for r in runs])
    test = stats.ttest_rel(with_dirt, without) if len(runs) > 1 else None
    # A few runs where the narrow scan loses the robot dominate the means: the signed-rank test and the medians
    # say how the typical run compares.
    ranks = stats.wilcoxon(with_dirt, without) if len(runs) > 1 and (with_dirt != without).any() else None
    return {"runs": len(runs), "mean_error_with_dirt_m": float(with_dirt.mean()),
            "mean_error_without_dirt_m": float(without.mean()),
            "relative_change": float(with_dirt.mean() / without.mean() - 1.0),
            "runs_lower_with_dirt": int((with_dirt < without).sum()),
            "paired_t_statistic": None if test is None else float(test.statistic),
            "paired_t_p_value": None if test is None else float(test.pvalue),
            "median_error_with_dirt_m": float(np.median(with_dirt)),
            "median_error_without_dirt_m": float(np.median(without)),
            "wilcoxon_p_value": None if ranks is None else float(ranks.pvalue),
            "steps_per_run": float(np.mean([len(r["with_dirt"]) for r in runs]))}


def plot(runs: list[dict], summary: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    with_dirt, count = per_step_means([r["with_dirt"] for r in runs])
    without, _ = per_step_means([r["without_dirt"] for r in runs])
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6), sharex=True, height_ratios=(3, 1))
    for values, key, label in ((without, "mean_error_without_dirt_m", "without"), (with_dirt, "mean_error_with_dirt_m",
                                                                                "with")):
        top.plot(values * 100, label=f"{label} dirt measurements (mean {summary[key] * 100:.2f} cm)")
    top.set_ylabel("translational error (cm)")
    p = summary["paired_t_p_value"]
    top.set_title(f"Fig. 7.7 in the simulator: most likely particle, {summary['runs']} paired runs"
                  + ("" if p is None else f", paired t-test p = {p:.3g}"))
    top.legend()
    bottom.plot(count)
    bottom.set_ylabel("runs")
    bottom.set_xlabel("filter step (10 Hz)")
    figure.tight_layout()
    save_figure_png(figure, path, dpi=90)


def report(summary: dict) -> None:
    print(f"{summary['runs']} runs, {summary['steps_per_run']:.0f} filter steps each on average: mean error of the "
          f"most likely particle {summary['mean_error_without_dirt_m'] * 100:.2f} cm without the dirt sensor, "
          f"{summary['mean_error_with_dirt_m'] * 100:.2f} cm with it ({summary['relative_change'] * 100:+.1f} %; "
          f"lower in {summary['runs_lower_with_dirt']} runs; paired t-test p {summary['paired_t_p_value']:.3g}); "
          f"medians over the runs {summary['median_error_without_dirt_m'] * 100:.2f} / "
          f"{summary['median_error_with_dirt_m'] * 100:.2f} cm, Wilcoxon signed-rank p "
          f"{summary['wilcoxon_p_value']:.3g}")


def write(out: Path, payload: dict, runs: list[dict]) -> None:
    summary = summarise(runs)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(out / "fig_7_7.json", "w") as handle:
        json.dump({**payload, "summary": summary, "runs": runs}, handle, default=float)
    plot(runs, summary, out / "fig_7_7.png")
    report(summary)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--cells", type=int, default=25)
    parser.add_argument("--particles", type=int, default=500)
    parser.add_argument("--odometry-alpha", type=float, default=0.1)
    parser.add_argument("--p-clean", type=float, default=0.8)
    parser.add_argument("--scenario", default="apartment_spots")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--batch", type=int, default=10, help="runs per batch; the results are written after each")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("results/benchmarks/dirt_aided_localisation"))
    parser.add_argument("--summarise", type=Path, help="a fig_7_7.json: its summary and plot again from its runs")
    args = parser.parse_args(argv)
    if args.summarise is not None:
        payload = json.loads(args.summarise.read_text())
        runs = payload.pop("runs")
        payload.pop("summary", None)
        write(args.summarise.parent, payload, runs)
        return 0
    began = time.perf_counter()
    candidates = reachable_cells(args.scenario)
    chosen = np.random.default_rng(args.seed).choice(len(candidates), args.cells, replace=False)
    spots = tuple((int(candidates[k][0]), int(candidates[k][1]), LAMBDAS[i % len(LAMBDAS)])
                  for i, k in enumerate(chosen))
    task = {"spots": spots, "p_clean": args.p_clean, "particles": args.particles, "scenario": args.scenario,
            "alpha": args.odometry_alpha}
    payload = {"machine": machine(), "versions": versions("numpy", "scipy", "pybullet"), "seed": args.seed,
               "spots": spots, "particles": args.particles, "odometry_alpha": args.odometry_alpha,
               "p_clean": args.p_clean, "scenario": args.scenario, "scan": vars(XTION)}
    runs: list[dict] = []
    for batch in range(math.ceil(args.runs / args.batch)):   # written after every batch: a stopped sweep keeps them
        count = min(args.batch, args.runs - len(runs))
        batch_seed = int(np.random.SeedSequence(args.seed, spawn_key=(batch,)).generate_state(1)[0])
        runs += run_sweep(one_run, [task] * count, workers=args.workers, seed=batch_seed, chunk_size=1,
                          description=f"paired runs {len(runs) + 1}-{len(runs) + count}")
        write(args.out, {**payload, "wall_s": time.perf_counter() - began}, runs)
    print(f"wrote {args.out / 'fig_7_7.json'} and fig_7_7.png in {time.perf_counter() - began:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

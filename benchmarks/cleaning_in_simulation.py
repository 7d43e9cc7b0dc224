"""Benchmark: thesis Fig. 7.6, the ch. 7 strategies in simulation over maps, shares of dirty cells and dirt levels.

    .venv/bin/python benchmarks/cleaning_in_simulation.py [--maps open_rectangle office apartment_spots
        apartment_recorded] [--percent 5 10 20] [--ranges 5-10 10-15 15-20 20-25 25-30] [--trials 100]
        [--p-clean 0.8] [--particles 500] [--workers 2] [--seed 0] [--out results/benchmarks/cleaning_in_simulation]
    .venv/bin/python benchmarks/cleaning_in_simulation.py --summarise <out>/fig_7_6.json [<other>/fig_7_6.json ...]
        [--out <folder>]

One trial: a map (a scenario with a clean floor), `percent` % of its reachable dirt cells drawn uniformly as the
dirty ones, each with lambda_0 uniform in the range and its true dirt a Poisson draw of lambda_0 (the prior is that
lambda_0); then every strategy on the same cells, true dirt and seed (benchmarks/cleaning_episodes.py: the
simulator core with the nodes' cores): replanning (ours), no replanning, systematic (0.025 m lane overlap) and
random bounce, stopped at the distance ours travelled (as the thesis does for Fig. 7.6). d_max 5, 1 - delta 99 %,
K particles, odometry noise alpha 0.02.

Per strategy and lambda_0 range, over all maps and shares (the thesis's Fig. 7.6 averages alike): the success rate
(every reachable cell's true dirt <= d_max at the end) with its Wilson 95 % interval, and the thesis's reading of
success beside it (the 99 % quantile of the true dirt left on the dirty cells <= d_max: with n dirty cells it
forgives about n / 100 of them, none of Table 7.1's 25), the remaining dirt (the
highest true dirt left on a reachable cell: the run succeeds when it is <= d_max; the middle plot marks d_max), the
distance, and Welch t-tests of ours against each other strategy on the remaining dirt and the distance (the thesis:
ours significantly lower remaining dirt than all, significantly shorter than systematic, at 5 %). The thesis ran 100
trials per map, share and range; the JSON records how many ran here. Results are written after every map and share
(<out>/fig_7_6.json and fig_7_6.png), so a long sweep stopped early keeps what it did; --summarise makes the table
and plot again from the trials of one or more such files (sweeps of other maps or shares, run apart, merged; their
p_clean, K and strategies must agree).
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
from high_confidence_cleaning import reachable_cells  # noqa: E402
from sweeps import run_sweep  # noqa: E402

from cleanbot_tools.files import atomic_write, save_figure_png  # noqa: E402

MAPS = ("open_rectangle", "office", "apartment_spots", "apartment_recorded")
STRATEGIES = ("replanning", "no_replanning", "systematic", "random_bounce")
RANGES = ("5-10", "10-15", "15-20", "20-25", "25-30")
D_MAX = 5.0


def parse_range(text: str) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in text.split("-"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a lambda_0 range is 'low-high', got '{text}'") from None
    if not 0 <= low <= high:
        raise argparse.ArgumentTypeError(f"a lambda_0 range needs 0 <= low <= high, got '{text}'")
    return low, high


def one_trial(task: dict, rng: np.random.Generator) -> dict:
    """Every strategy on one trial's dirty cells, true dirt and seed; random bounce stops at ours' distance."""
    candidates = task["candidates"]
    count = max(1, round(task["percent"] / 100 * len(candidates)))
    chosen = rng.choice(len(candidates), count, replace=False)
    low, high = task["range"]
    spots = tuple((int(candidates[k][0]), int(candidates[k][1]), float(rng.uniform(low, high))) for k in chosen)
    episode_seed = int(rng.integers(2**31 - 1))
    results = {}
    for strategy in task["strategies"]:
        budget_m = results["replanning"]["distance_m"] if strategy in ("random_bounce", "roomba") else math.inf
        setup = EpisodeSetup(strategy, spots, p_clean=task["p_clean"], particles=task["particles"],
                             scenario=task["map"], budget_m=budget_m)
        result = run_episode(setup, np.random.default_rng(episode_seed))
        results[strategy] = {k: getattr(result, k) for k in ("success", "distance_m", "time_s", "path_changes",
                                                            "max_dirt_left_anywhere", "above_d_max", "finished",
                                                            "mean_pose_error_m", "wall_s", "bumps", "dirt_left")}
    return {"map": task["map"], "percent": task["percent"], "range": task["range_name"], "cells": count,
            "results": results}


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for z 1.96)."""
    if trials == 0:
        return (math.nan, math.nan)
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return (max(0.0, centre - half), min(1.0, centre + half))


def _welch_p(ours: list[float], other: list[float]) -> float | None:
    """Two-sided Welch t-test p-value (None with fewer than two values a side, or both sides constant)."""
    if len(ours) < 2 or len(other) < 2 or (np.ptp(ours) == 0 and np.ptp(other) == 0):
        return None
    return float(stats.ttest_ind(ours, other, equal_var=False).pvalue)


def summarise(trials: list[dict], strategies, ranges) -> dict:
    """Per lambda_0 range and strategy, over every map and share: success rate with its Wilson interval, mean
    remaining dirt and distance with their 95 % t intervals, and the t-tests against ours."""
    table = {}
    for name in ranges:
        rows = [t for t in trials if t["range"] == name]
        table[name] = {}
        for strategy in strategies:
            done = [t["results"][strategy] for t in rows if strategy in t["results"]]
            if not done:
                continue
            successes = sum(r["success"] for r in done)
            left = [float(r["max_dirt_left_anywhere"]) for r in done]
            quantile_ok = sum(float(np.quantile(r["dirt_left"], 0.99)) <= D_MAX for r in done)
            distance = [float(r["distance_m"]) for r in done]
            entry = {"trials": len(done), "successes": int(successes), "quantile_successes": int(quantile_ok),
                     "success_rate": successes / len(done), "success_interval": wilson_interval(successes, len(done)),
                     "remaining_dirt": float(np.mean(left)), "remaining_dirt_interval": _t_interval(left),
                     "distance_m": float(np.mean(distance)), "distance_interval": _t_interval(distance)}
            if strategy != "replanning" and "replanning" in strategies:
                ours = [t["results"]["replanning"] for t in rows if strategy in t["results"]]
                entry["p_remaining_dirt_vs_ours"] = _welch_p([float(r["max_dirt_left_anywhere"]) for r in ours], left)
                entry["p_distance_vs_ours"] = _welch_p([float(r["distance_m"]) for r in ours], distance)
            table[name][strategy] = entry
    return table


def _t_interval(values: list[float]) -> tuple[float, float]:
    if len(values) < 2:
        return (math.nan, math.nan)
    mean, sem = float(np.mean(values)), float(stats.sem(values))
    if sem == 0:
        return (mean, mean)
    return tuple(float(v) for v in stats.t.interval(0.95, len(values) - 1, loc=mean, scale=sem))


def report(table: dict) -> None:
    print("lambda_0 | strategy | success (Wilson 95 %; by the 99 % quantile over the dirty cells) | "
          "remaining dirt (highest true dirt left) | distance m | "
          "t-test p vs ours: remaining dirt, distance")
    for name, rows in table.items():
        for strategy, row in rows.items():
            low, high = row["success_interval"]
            tests = ""
            if "p_remaining_dirt_vs_ours" in row:
                tests = f"  p {_fmt(row['p_remaining_dirt_vs_ours'])}, {_fmt(row['p_distance_vs_ours'])}"
            print(f"  {name:6s} {strategy:14s} {row['successes']:3d}/{row['trials']:<3d} ({low:.2f}-{high:.2f}; "
                  f"99 % quantile {row['quantile_successes']}) "
                  f"{row['remaining_dirt']:6.1f} {row['distance_m']:7.1f}{tests}")


def _fmt(p: float | None) -> str:
    return "-" if p is None else f"{p:.3g}"


def plot(table: dict, path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    names = list(table)
    x = np.arange(len(names))
    strategies = [s for s in STRATEGIES if any(s in table[n] for n in names)]
    width = 0.8 / max(1, len(strategies))
    for k, strategy in enumerate(strategies):
        for ax, key, interval in zip(axes, ("success_rate", "remaining_dirt", "distance_m"),
                                     ("success_interval", "remaining_dirt_interval", "distance_interval")):
            values = np.array([table[n].get(strategy, {}).get(key, np.nan) for n in names], float)
            bounds = np.array([table[n].get(strategy, {}).get(interval, (np.nan, np.nan)) for n in names], float)
            errors = np.abs(bounds.T - values)
            ax.bar(x + k * width, values, width, yerr=np.nan_to_num(errors), capsize=2, label=strategy)
    for ax, label in zip(axes, ("success rate", "highest true dirt left (specks)", "distance (m)")):
        ax.set_xticks(x + width * (len(strategies) - 1) / 2, names)
        ax.set_xlabel("lambda_0 of the dirty cells")
        ax.set_ylabel(label)
    axes[1].axhline(D_MAX, color="k", linestyle=":", label="d_max")
    axes[0].set_ylim(0, 1.05)
    axes[0].legend(fontsize=8)
    figure.suptitle(title)
    figure.tight_layout()
    save_figure_png(figure, path, dpi=90)


def write(out: Path, payload: dict, trials: list[dict]) -> None:
    table = summarise(trials, payload["strategies"], payload["ranges"])
    payload = {**payload, "table": table, "trials": trials}
    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(out / "fig_7_6.json", "w") as handle:
        json.dump(payload, handle, indent=1, default=float)
    counts = sorted({(t["map"], t["percent"]) for t in trials})
    plot(table, out / "fig_7_6.png", f"Fig. 7.6 in the simulator: {len(trials)} trials over "
         f"{', '.join(f'{m} {p:g} %' for m, p in counts)}; p_clean {payload['p_clean']}, K {payload['particles']}")


def merged_sweeps(paths: list[Path]) -> tuple[dict, list[dict]]:
    """The payload (maps, shares and wall time of all) and the trials of one or more fig_7_6.json files."""
    payload, trials = None, []
    for path in paths:
        other = json.loads(path.read_text())
        trials += other.pop("trials")
        other.pop("table", None)
        if payload is None:
            payload = other
            continue
        for key in ("p_clean", "particles", "strategies", "d_max", "confidence"):
            if other[key] != payload[key]:
                raise SystemExit(f"{path}: its {key} {other[key]} is not {payload[key]} of {paths[0]}")
        payload["maps"] = list(dict.fromkeys(payload["maps"] + other["maps"]))
        payload["percent"] = sorted(set(payload["percent"]) | set(other["percent"]))
        payload["ranges"] = list(dict.fromkeys(payload["ranges"] + other["ranges"]))
        payload["wall_s"] = payload.get("wall_s", 0.0) + other.get("wall_s", 0.0)
    payload["merged_from"] = [str(p) for p in paths]
    return payload, trials


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--maps", nargs="+", default=list(MAPS))
    parser.add_argument("--percent", type=float, nargs="+", default=[5.0, 10.0, 20.0])
    parser.add_argument("--ranges", nargs="+", default=list(RANGES))
    parser.add_argument("--trials", type=int, default=100, help="per map, share and range (the thesis: 100)")
    parser.add_argument("--strategies", nargs="+", default=list(STRATEGIES), choices=STRATEGIES + ("roomba",))
    parser.add_argument("--p-clean", type=float, default=0.8)
    parser.add_argument("--particles", type=int, default=500)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, help="default: results/benchmarks/cleaning_in_simulation")
    parser.add_argument("--summarise", type=Path, nargs="+", help="fig_7_6.json files: the table and plot again from "
                        "their trials, merged (into --out if given, else the first file's folder)")
    args = parser.parse_args(argv)
    if args.summarise is not None:
        payload, trials = merged_sweeps(args.summarise)
        write(args.out or args.summarise[0].parent, payload, trials)
        report(summarise(trials, payload["strategies"], payload["ranges"]))
        return 0
    if "replanning" not in args.strategies:
        parser.error("the strategies must include replanning (the others are compared with it)")
    ranges = {name: parse_range(name) for name in args.ranges}
    args.out = args.out or Path("results/benchmarks/cleaning_in_simulation")
    began = time.perf_counter()
    payload = {"machine": machine(), "versions": versions("numpy", "scipy", "pybullet", "elkai"), "seed": args.seed,
               "maps": args.maps, "percent": args.percent, "ranges": args.ranges, "trials_per_cell": args.trials,
               "strategies": args.strategies, "p_clean": args.p_clean, "particles": args.particles, "d_max": D_MAX,
               "confidence": 0.99}
    trials: list[dict] = []
    for m, name in enumerate(args.maps):
        candidates = reachable_cells(name)
        for s, percent in enumerate(args.percent):
            tasks = [{"map": name, "percent": percent, "range": ranges[r], "range_name": r, "candidates": candidates,
                      "strategies": args.strategies, "p_clean": args.p_clean, "particles": args.particles}
                     for r in args.ranges for _ in range(args.trials)]
            # Each map and share its own seed stream, so adding a map or share leaves the others' trials as they were.
            group_seed = int(np.random.SeedSequence(args.seed, spawn_key=(m, s)).generate_state(1)[0])
            trials += run_sweep(one_trial, tasks, workers=args.workers, seed=group_seed, chunk_size=1,
                                description=f"{name} {percent:g} %")
            payload["wall_s"] = time.perf_counter() - began
            write(args.out, payload, trials)
    report(summarise(trials, args.strategies, args.ranges))
    print(f"wrote {args.out / 'fig_7_6.json'} and fig_7_6.png in {time.perf_counter() - began:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

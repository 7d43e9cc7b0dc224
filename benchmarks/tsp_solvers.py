"""Benchmark: the TSP/GTSP solver layer on every TSPLIB and GTSPLIB instance of the shared data, every backend.

    .venv/bin/python benchmarks/tsp_solvers.py [--seed 0] [--ortools-time-limit 3] [--only tsp|gtsp|generated]
        [--generated 500 750 1000] [--data ../shared/data]

TSP rows: `lkh` (the default) and `ortools` (guided local search for --ortools-time-limit seconds). GTSP rows:
`default` (the g-tour improver alone from a greedy tour: tsp.DEFAULT_GTSP_RESTARTS runs, tsp.LARGE_GTSP_RESTARTS
warm runs above gtsp.NEAR_FROM_CLUSTERS clusters), `lkh + improver (before)` (the pipeline of the default until
issue 16, on today's improver: LKH on the same-size transformation, then four runs of 25 iterations per cluster),
`lkh transform only` (the thesis's method, Sec. 4.1.3: LKH on the transformation and the exact node choice, no
improver) and `ortools` (the transformation with OR-Tools, then the improver, --ortools-time-limit seconds in all).
Reference values (optima / best known) are read from the data folders' README.md. Beside the shared files, GTSP
instances generated here (--generated sizes; random uniform points, EUC_2D, the GTSPLIB clustering rule of
cleanbot_coverage.tsplib.gtsplib_clusters, seeded): their reference is the best tour of this run, a `long run`
(eight runs of the improver at 500 iterations per cluster, ten times the default's effort per run) among the rows.
Every figure is computed here; the jitted code (both local searches) is compiled (or loaded from its cache) before
the clock starts. Writes results/benchmarks/tsp_solvers.json.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import machine, versions, write_result  # noqa: E402


def reference_values(readme: Path) -> dict[str, int]:
    """Pairs `| name | value |` from the README's tables."""
    values = {}
    for line in readme.read_text().splitlines():
        if not line.startswith("|"):
            continue
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        for name, value in zip(cells[0::2], cells[1::2]):
            if value.isdigit() and name:
                values[name] = int(value)
    return values


def configurations(ortools_time_limit_s: float):
    tsp = [("lkh", {"backend": "lkh"}), ("ortools", {"backend": "ortools", "time_limit_s": ortools_time_limit_s})]
    gtsp = [("default", {}),
            ("lkh + improver (before)", {"backend": "lkh", "restarts": 4, "iterations_per_cluster": 25}),
            ("lkh transform only", {"backend": "lkh", "improvement_iterations": 0}),
            ("ortools", {"backend": "ortools", "time_limit_s": ortools_time_limit_s})]
    return tsp, gtsp


LONG_RUN = ("long run", {"backend": "lns", "restarts": 8, "iterations_per_cluster": 500})


def gtsp_options(options: dict, clusters: int) -> dict:
    """solve_gtsp's keywords: iterations_per_cluster becomes improvement_iterations by the layer's own rule."""
    from cleanbot_coverage.tsp import improvement_iterations_for

    options = dict(options)
    per = options.pop("iterations_per_cluster", None)
    if per is not None:
        options["improvement_iterations"] = improvement_iterations_for(clusters, per)
    return options


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--ortools-time-limit", type=float, default=3.0)
    parser.add_argument("--only", choices=["tsp", "gtsp", "generated"])
    parser.add_argument("--generated", type=int, nargs="*", default=[500, 750, 1000],
                        help="sizes of the generated GTSP instances (none: skip them)")
    parser.add_argument(
        "--data",
        default=os.environ.get("CLEANBOT_DATA", str(Path(__file__).resolve().parents[1] / ".." / "shared" / "data")),
    )
    args = parser.parse_args()
    data = Path(args.data)
    if not (data / "tsplib").is_dir() or not (data / "gtsplib").is_dir():
        print(f"tsp_solvers: {data}/tsplib or {data}/gtsplib not found; set CLEANBOT_DATA=/path/to/shared/data",
              file=sys.stderr)
        return 2

    from tqdm import tqdm

    from cleanbot_coverage.tsp import DEFAULT_BACKEND, DEFAULT_GTSP_BACKEND, solve_gtsp, solve_tsp
    from cleanbot_coverage.tsplib import random_euclidean_gtsp, read_tsplib

    tsp_configs, gtsp_configs = configurations(args.ortools_time_limit)
    jobs = []
    if args.only in (None, "tsp"):
        references = reference_values(data / "tsplib" / "README.md")
        for path in sorted((data / "tsplib").glob("*.tsp")):
            jobs += [("TSP", path, references, label, options) for label, options in tsp_configs]
    if args.only in (None, "gtsp"):
        references = reference_values(data / "gtsplib" / "README.md")
        for path in sorted((data / "gtsplib").glob("*.gtsp")):
            jobs += [("GTSP", path, references, label, options) for label, options in gtsp_configs]
    if args.only in (None, "generated"):
        for k, size in enumerate(args.generated):
            instance = random_euclidean_gtsp(size, np.random.default_rng([args.seed, k]))
            jobs += [("generated", instance, None, label, options) for label, options in gtsp_configs + [LONG_RUN]]

    # Compile (or load) the jitted improver before any clock runs.
    rng = np.random.default_rng(args.seed)
    warm_up = solve_gtsp(rng.uniform(1, 10, (24, 24)), [list(range(k, k + 2)) for k in range(0, 24, 2)])
    large = random_euclidean_gtsp(500, rng)     # above gtsp.NEAR_FROM_CLUSTERS: the near-cluster search
    solve_gtsp(large.costs, large.clusters, improvement_iterations=500, restarts=1)

    rows = []
    for problem, path, references, label, options in tqdm(jobs, desc="instances x backends", file=sys.stderr):
        instance = path if problem == "generated" else read_tsplib(path)
        if references is not None and instance.name not in references:
            raise SystemExit(f"tsp_solvers: no reference value for {instance.name} in {path.parent / 'README.md'}")
        if problem == "TSP":
            tour = solve_tsp(instance.costs, seed=args.seed, **options)
            assert sorted(tour.order) == list(range(instance.dimension))
        else:
            tour = solve_gtsp(instance.costs, instance.clusters, seed=args.seed,
                              **gtsp_options(options, len(instance.clusters)))
            owner = {int(v): k for k, c in enumerate(instance.clusters) for v in c}
            assert sorted(owner[v] for v in tour.order) == list(range(len(instance.clusters)))
        rows.append({"problem": problem, "instance": instance.name, "n": instance.dimension,
                     "clusters": len(instance.clusters) if instance.clusters is not None else None,
                     "backend": label, "reference": None if references is None else references[instance.name],
                     "cost": tour.cost, "seconds": tour.seconds})
    for row in rows:    # a generated instance's reference: the best tour found for it in this run
        if row["reference"] is None:
            row["reference"] = min(r["cost"] for r in rows if r["instance"] == row["instance"])
        row["gap_percent"] = 100.0 * (row["cost"] - row["reference"]) / row["reference"]

    print(f"{'problem':7} {'instance':10} {'n':>4} {'m':>3} {'backend':19} {'reference':>9} {'ours':>9} "
          f"{'gap %':>6} {'s':>6}")
    for row in rows:
        clusters = "" if row["clusters"] is None else row["clusters"]
        print(f"{row['problem']:7} {row['instance']:10} {row['n']:>4} {clusters:>3} {row['backend']:19} "
              f"{row['reference']:>9} {row['cost']:>9.0f} {row['gap_percent']:>6.2f} {row['seconds']:>6.2f}")
    summary = []
    print()
    print(f"{'problem':7} {'backend':19} {'instances':>9} {'mean gap %':>10} {'max gap %':>9} {'max s':>6} "
          f"{'at reference':>12}")
    for problem, configs in (("TSP", tsp_configs), ("GTSP", gtsp_configs), ("generated", gtsp_configs + [LONG_RUN])):
        for label, _ in configs:
            chosen = [r for r in rows if r["problem"] == problem and r["backend"] == label]
            if not chosen:
                continue
            gaps = np.array([r["gap_percent"] for r in chosen])
            seconds = np.array([r["seconds"] for r in chosen])
            entry = {"problem": problem, "backend": label, "instances": len(chosen), "mean_gap_percent": gaps.mean(),
                     "max_gap_percent": gaps.max(), "max_seconds": seconds.max(),
                     "at_reference": int((gaps <= 1e-9).sum())}
            summary.append(entry)
            print(f"{problem:7} {label:19} {len(chosen):>9} {gaps.mean():>10.3f} {gaps.max():>9.3f} "
                  f"{seconds.max():>6.2f} {entry['at_reference']:>12}")
    info = machine()
    print(f"\nseed {args.seed}; defaults: TSP {DEFAULT_BACKEND}, GTSP {DEFAULT_GTSP_BACKEND}; {info['cpu']}, "
          f"{info['cores']} cores; warm-up {warm_up.seconds:.2f} s")
    path = write_result("tsp_solvers", {
        "seed": args.seed, "ortools_time_limit_s": args.ortools_time_limit, "machine": info,
        "versions": versions("elkai", "ortools", "numba", "numpy"), "warm_up_s": warm_up.seconds,
        "default_backend": {"tsp": DEFAULT_BACKEND, "gtsp": DEFAULT_GTSP_BACKEND},
        "rows": rows, "summary": summary})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

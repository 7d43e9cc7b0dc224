"""Sweep runner for the Monte Carlo benchmarks (ch. 6 and 7): episodes over a Dask distributed cluster, one seed each.

    run_sweep(episode_fn, tasks, workers=2, scheduler=None, seed=0) -> [episode_fn(task, rng) for each task, in order]
    sweep_client(workers=2, scheduler=None)    a client to share between several sweeps (one cluster start-up)

Every task i gets its own random stream, the i-th child of numpy.random.SeedSequence(seed).spawn(...)
(SeedSequence(seed, spawn_key=(i,)) is that child), so a task's result depends on (seed, i) and its parameters only:
the same for 1 or 2 workers, for any chunking and any scheduler. The episode function is a plain top-level function
(params, rng) -> result, or (params, seed) -> result with seed_as="int" (a 64-bit int drawn from the same child);
a cluster of --scheduler gets the benchmark modules by Client.upload_file, so its workers need only the venv's
packages (and a function of a script run as __main__ travels by value with cloudpickle). Tasks travel in chunks,
several episodes per future, so the scheduler's cost per future stays small against the work; a tqdm bar counts the
episodes of finished chunks. The default cluster is a distributed.LocalCluster of `workers` processes with one
thread each (the same code path for 1 worker as for 2, nothing runs in the calling process); --scheduler
tcp://host:port uses a running cluster instead.

    .venv/bin/python benchmarks/sweeps.py [--workers 2] [--tasks 2000] [--repeats 3] [--episodes 60]
        [--ray-json /tmp/ray_overhead.json]
    /tmp/rayvenv/bin/python benchmarks/sweeps.py --ray-only --ray-json /tmp/ray_overhead.json   (Ray's side)

measures on this machine: a LocalCluster's start-up for 1 and 2 workers (Client ready, all workers connected),
the cost per future of --tasks trivial tasks (one future each, and through run_sweep's chunks), and the speed-up of
2 workers over 1 on a real sweep (policy_grids' bounded-dirt episodes, 3x34 and 10x10, every d_max); writes
results/benchmarks/sweeps.json (with the Ray figures of --ray-json when given).

Dask or Ray, measured with the commands above (`--episodes 100`; 2-core AMD EPYC shared with other jobs: load average
about 4 during both; medians of 3 start-ups; 2000 trivial tasks on the warm cluster, one future / Ray task each):

| engine | start-up, 1 / 2 workers | per task, 1 / 2 workers |
|---|---|---|
| Dask distributed 2026.8.0: LocalCluster (processes, 1 thread each), all connected | 0.77 / 1.46 s | 4.17 / 4.52 ms |
| Dask, the same tasks through run_sweep (16 chunks per worker) | | 0.27 / 0.49 ms |
| Ray 2.60.0 (throw-away venv /tmp/rayvenv): ray.init + one task on every worker | 2.65 / 4.04 s | 1.21 / 0.87 ms |

(/tmp/rayvenv: python3 -m venv /tmp/rayvenv; /tmp/rayvenv/bin/pip install ray==2.60.0 numpy; it installed in
well under 5 minutes.)

Ray's cost per task is a quarter of Dask's, its start-up two to three times Dask's. A sweep here submits a few dozen
chunks of many episodes (50 ms to 1 s each), so the cost per future is paid per chunk (well under a second per
sweep on either engine) and the start-up is paid per sweep: Dask starts faster, is in the lock already (Ray would
be a second engine outside it), and is the engine used.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

BENCHMARKS = Path(__file__).resolve().parent
CHUNKS_PER_WORKER = 16        # enough chunks to balance uneven episodes, few enough that futures cost nothing


class SweepError(RuntimeError):
    """A sweep that could not run: no cluster reachable, or an episode that raised (with its task index)."""


def task_rng(seed: int, index: int) -> np.random.Generator:
    """The random stream of task `index`: the index-th child of SeedSequence(seed).spawn(...)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


def task_seed(seed: int, index: int) -> int:
    """A 64-bit integer seed from the same child, for episode functions that take (params, seed)."""
    return int(np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(1, np.uint64)[0])


def run_chunk(episode_fn: Callable, indexed_tasks: Sequence[tuple[int, object]], seed: int, seed_as: str) -> list:
    """Run one chunk in a worker: every task with its own stream (what a future carries)."""
    results = []
    for index, params in indexed_tasks:
        randomness = task_rng(seed, index) if seed_as == "generator" else task_seed(seed, index)
        try:
            results.append(episode_fn(params, randomness))
        except Exception as exc:
            # A built-in type: the caller can unpickle it whatever the worker had on its path.
            raise RuntimeError(f"episode {index} ({params!r}) raised {type(exc).__name__}: {exc}") from exc
    return results


_UPLOADED: dict[str, set[str]] = {}     # client id -> benchmark modules uploaded to its cluster


def _upload_benchmark_modules(client, episode_fn: Callable) -> None:
    """A cluster not started here (--scheduler) has no benchmarks/ on its path: send it this module and the
    episode's (Client.upload_file, which also imports them on the scheduler, where the task graph is unpickled).
    An episode function of a script run as __main__ travels by value (cloudpickle) anyway."""
    if client.cluster is not None:
        return          # our LocalCluster: its worker processes start with this process's sys.path
    done = _UPLOADED.setdefault(client.id, set())
    for name in (__name__, episode_fn.__module__):
        source = getattr(sys.modules.get(name), "__file__", None)
        if name == "__main__" or not source or Path(source).resolve().parent != BENCHMARKS:
            continue
        if str(Path(source).resolve()) not in done:
            client.upload_file(str(Path(source).resolve()))
            done.add(str(Path(source).resolve()))


@contextmanager
def sweep_client(workers: int = 2, scheduler: str | None = None, connect_timeout_s: float = 10.0):
    """A distributed.Client: on a new LocalCluster of `workers` single-threaded processes, or on `scheduler`."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler is None:
        if workers < 1:
            raise ValueError(f"a sweep needs at least one worker, got {workers}")
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                          silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            client.wait_for_workers(workers)
            yield client
        return
    try:
        client = Client(scheduler, timeout=connect_timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"no Dask scheduler reachable at {scheduler!r} within {connect_timeout_s:g} s "
                         f"({type(exc).__name__}: {exc}); start one with `dask scheduler` and `dask worker "
                         f"tcp://host:port`, or leave --scheduler out for a local cluster") from None
    try:
        yield client
    finally:
        client.close()


def chunked(count: int, chunk_size: int) -> list[range]:
    return [range(begin, min(begin + chunk_size, count)) for begin in range(0, count, chunk_size)]


def run_sweep(episode_fn: Callable, tasks: Sequence, workers: int = 2, scheduler: str | None = None, seed: int = 0,
              progress: bool = True, *, client=None, chunk_size: int | None = None, seed_as: str = "generator",
              description: str = "episodes", connect_timeout_s: float = 10.0) -> list:
    """episode_fn(task, rng) for every task, in task order; task i draws from task_rng(seed, i).

    client: a distributed.Client to use (from sweep_client); otherwise one is made from workers / scheduler for
    this sweep. chunk_size: tasks per future (default: the tasks spread over 16 chunks per worker).
    """
    if seed_as not in ("generator", "int"):
        raise ValueError(f"seed_as must be 'generator' or 'int', got {seed_as!r}")
    tasks = list(tasks)
    if not tasks:
        return []
    if client is None:
        with sweep_client(workers, scheduler, connect_timeout_s) as own:
            return run_sweep(episode_fn, tasks, seed=seed, progress=progress, client=own, chunk_size=chunk_size,
                             seed_as=seed_as, description=description)
    from distributed import as_completed
    from tqdm import tqdm

    _upload_benchmark_modules(client, episode_fn)
    if chunk_size is None:
        threads = max(1, sum(client.nthreads().values()))
        chunk_size = max(1, math.ceil(len(tasks) / (CHUNKS_PER_WORKER * threads)))
    chunks = chunked(len(tasks), chunk_size)
    futures = [client.submit(run_chunk, episode_fn, [(i, tasks[i]) for i in chunk], seed, seed_as, pure=False)
               for chunk in chunks]
    sizes = {future.key: len(chunk) for future, chunk in zip(futures, chunks)}
    try:
        with tqdm(total=len(tasks), desc=description, unit="ep", file=sys.stderr, disable=not progress,
                  smoothing=0.1) as bar:
            for future in as_completed(futures):
                if future.status == "error":
                    try:
                        future.result()
                    except Exception as exc:
                        raise SweepError(str(exc)) from exc
                bar.update(sizes[future.key])
        return [result for future in futures for result in future.result()]
    finally:
        client.cancel(futures)


# ---- measurements of the runner (and of Ray, from its own venv) -----------------------------------------------

def trivial_task(params, rng):
    return params


def _trivial_remote(x):
    return x


def measure_dask(workers: int, tasks: int, repeats: int) -> dict:
    """Start-up of a LocalCluster (until every worker is connected), then per-task costs on the warm cluster."""
    import logging

    from distributed import Client, LocalCluster

    startups, closes = [], []
    for repeat in range(repeats):
        begin = time.perf_counter()
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
        client = Client(cluster)
        client.wait_for_workers(workers)
        startups.append(time.perf_counter() - begin)
        if repeat == repeats - 1:
            client.gather(client.map(_trivial_remote, range(50), pure=False))    # warm
            begin = time.perf_counter()
            client.gather(client.map(_trivial_remote, range(tasks), pure=False))
            per_future = (time.perf_counter() - begin) / tasks
            begin = time.perf_counter()
            run_sweep(trivial_task, list(range(tasks)), client=client, progress=False)
            per_task_chunked = (time.perf_counter() - begin) / tasks
        begin = time.perf_counter()
        client.close()
        cluster.close()
        closes.append(time.perf_counter() - begin)
    return {"engine": "dask", "workers": workers, "startup_s": startups,
            "startup_median_s": statistics.median(startups), "close_median_s": statistics.median(closes),
            "tasks": tasks, "per_task_one_future_each_s": per_future,
            "per_task_run_sweep_chunks_s": per_task_chunked, "load_average": os.getloadavg()}


def measure_ray(workers: int, tasks: int, repeats: int) -> dict:
    """ray.init until it returns, then until every worker answered one task; then per-task cost of `tasks`."""
    import ray

    remote = ray.remote(num_cpus=1)(_trivial_remote)
    inits, readies, per_task = [], [], None
    for repeat in range(repeats):
        begin = time.perf_counter()
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, logging_level="error")
        inits.append(time.perf_counter() - begin)
        ray.get([remote.remote(i) for i in range(workers)])
        readies.append(time.perf_counter() - begin)
        if repeat == repeats - 1:
            ray.get([remote.remote(i) for i in range(50)])
            begin = time.perf_counter()
            ray.get([remote.remote(i) for i in range(tasks)])
            per_task = (time.perf_counter() - begin) / tasks
        ray.shutdown()
    return {"engine": "ray", "version": ray.__version__, "workers": workers, "init_s": inits,
            "init_median_s": statistics.median(inits), "startup_s": readies,
            "startup_median_s": statistics.median(readies), "tasks": tasks, "per_task_one_future_each_s": per_task,
            "load_average": os.getloadavg()}


def measure_speedup(episodes: int, seed: int) -> dict:
    """One real sweep (policy_grids' bounded-dirt episodes) on 1 and on 2 workers: wall time on a started cluster,
    and whether the results agree bit for bit."""
    import policy_grids

    tasks = policy_grids.bounded_dirt_tasks([(3, 34), (10, 10)], policy_grids.D_MAX_GRID, episodes,
                                            policy_grids.START, policy_grids.MAX_TRIALS)
    walls, results = {}, {}
    for workers in (1, 2):
        with sweep_client(workers) as client:
            begin = time.perf_counter()
            results[workers] = run_sweep(policy_grids.bounded_dirt_episode, tasks, client=client, seed=seed,
                                         description=f"speed-up sweep, {workers} worker(s)")
            walls[workers] = time.perf_counter() - begin
    return {"sweep": "policy_grids bounded dirt, shapes 3x34 and 10x10, d_max " +
                     " ".join(str(d) for d in policy_grids.D_MAX_GRID),
            "episodes": len(tasks), "seed": seed, "wall_s": {str(k): v for k, v in walls.items()},
            "speedup_2_over_1": walls[1] / walls[2], "identical": results[1] == results[2],
            "load_average": os.getloadavg()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", type=int, default=2000, help="trivial tasks for the per-task cost")
    parser.add_argument("--repeats", type=int, default=3, help="cluster start-ups per worker count")
    parser.add_argument("--episodes", type=int, default=60,
                        help="episodes per shape of the real sweep for the speed-up (0: skip)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--ray-only", action="store_true",
                        help="measure Ray alone (run with a Python that has ray) and write --ray-json")
    parser.add_argument("--ray-json", help="Ray's figures: written with --ray-only, read otherwise")
    args = parser.parse_args()

    if args.ray_only:
        rows = [measure_ray(workers, args.tasks, args.repeats) for workers in (1, 2)]
        for row in rows:
            print(f"ray {row['version']} {row['workers']} worker(s): init {row['init_median_s']:.2f} s, ready "
                  f"{row['startup_median_s']:.2f} s, {1000 * row['per_task_one_future_each_s']:.3f} ms per task")
        if args.ray_json:
            Path(args.ray_json).write_text(json.dumps(rows, indent=2))
        return 0

    sys.path.insert(0, str(BENCHMARKS))
    from common import machine, versions, write_result

    rows = [measure_dask(workers, args.tasks, args.repeats) for workers in (1, 2)]
    if args.ray_json:
        rows += json.loads(Path(args.ray_json).read_text())
    print(f"{'engine':6} {'workers':>7} {'start-up s':>10} {'ms/task':>8} {'ms/task chunked':>15}")
    for row in rows:
        chunked_ms = row.get("per_task_run_sweep_chunks_s")
        print(f"{row['engine']:6} {row['workers']:>7} {row['startup_median_s']:>10.2f} "
              f"{1000 * row['per_task_one_future_each_s']:>8.3f} "
              f"{'' if chunked_ms is None else f'{1000 * chunked_ms:.3f}':>15}")
    speedup = None
    if args.episodes > 0:
        speedup = measure_speedup(args.episodes, args.seed)
        print(f"real sweep, {speedup['episodes']} episodes: 1 worker {speedup['wall_s']['1']:.1f} s, 2 workers "
              f"{speedup['wall_s']['2']:.1f} s, speed-up {speedup['speedup_2_over_1']:.2f}, identical "
              f"{speedup['identical']}")
    path = write_result("sweeps", {"overhead": rows, "speedup": speedup, "arguments": vars(args),
                                   "machine": machine(),
                                   "versions": versions("dask", "distributed", "cloudpickle", "numpy", "tqdm")})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

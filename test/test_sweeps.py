"""The sweep runner of the Monte Carlo benchmarks (benchmarks/sweeps.py) on policy_grids' bounded-dirt episodes:
a sweep's results depend on its seed and tasks only, not on the number of workers or the chunking."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest

# benchmarks/ is a folder of scripts, neither a package nor installed; its scripts import each other as top-level
# modules (sys.path gets their folder), and so does this test.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import policy_grids  # noqa: E402
import sweeps  # noqa: E402

SEED = 7
TASKS = policy_grids.bounded_dirt_tasks([(3, 34), (10, 10)], (6, 12), episodes=12)


@pytest.fixture(scope="module")
def two_workers():
    with sweeps.sweep_client(workers=2) as client:
        yield client


@pytest.fixture(scope="module")
def one_worker_results():
    return sweeps.run_sweep(policy_grids.bounded_dirt_episode, TASKS, workers=1, seed=SEED, progress=False)


def test_a_sweep_gives_identical_results_on_one_and_on_two_workers(one_worker_results, two_workers):
    assert len(two_workers.nthreads()) == 2
    two = sweeps.run_sweep(policy_grids.bounded_dirt_episode, TASKS, client=two_workers, seed=SEED, chunk_size=3,
                           progress=False)
    assert two == one_worker_results
    assert len(one_worker_results) == len(TASKS)


def test_each_task_draws_the_spawned_child_of_the_sweep_seed(one_worker_results):
    children = np.random.SeedSequence(SEED).spawn(len(TASKS))
    for index in (0, 5, 17):
        here = policy_grids.bounded_dirt_episode(TASKS[index], np.random.default_rng(children[index]))
        assert here == one_worker_results[index]


def test_another_seed_gives_other_results(one_worker_results, two_workers):
    other = sweeps.run_sweep(policy_grids.bounded_dirt_episode, TASKS, client=two_workers, seed=SEED + 1,
                             progress=False)
    assert [r["traversed"] for r in other] != [r["traversed"] for r in one_worker_results]
    # and the episodes within one sweep differ from each other too (each has its own stream)
    assert len({tuple(r["traversed"]) for r in one_worker_results}) > len(TASKS) // 2


def test_an_episode_that_raises_fails_the_sweep_naming_the_episode(two_workers):
    tasks = TASKS[:2] + [{**TASKS[2], "d_max": (-1,)}]
    with pytest.raises(sweeps.SweepError, match=r"episode 2 .*d_max must be a non-negative number"):
        sweeps.run_sweep(policy_grids.bounded_dirt_episode, tasks, client=two_workers, progress=False)


def test_an_unreachable_scheduler_fails_quickly_with_a_clear_error():
    begin = time.perf_counter()
    with pytest.raises(sweeps.SweepError, match=r"no Dask scheduler reachable at 'tcp://127\.0\.0\.1:9' within 2 s"):
        sweeps.run_sweep(policy_grids.bounded_dirt_episode, TASKS[:1], scheduler="tcp://127.0.0.1:9", seed=SEED,
                         connect_timeout_s=2.0, progress=False)
    assert time.perf_counter() - begin < 15.0

"""The ROS-free ch. 7 episode runner (benchmarks/cleaning_episodes.py) that Table 7.1 and Fig. 7.6 run on: a
replanning episode ends by itself with every dirty cell below d_max, the same seed gives the same drive, and an
unknown strategy is refused."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

# benchmarks/ is a folder of scripts; its modules import each other as top-level modules, and so does this test.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from cleaning_episodes import EpisodeSetup, run_episode  # noqa: E402

SPOTS = ((15, 20, 10.0), (22, 25, 15.0), (20, 35, 25.0))     # (row, col, lambda_0) in the living room


def test_a_replanning_episode_cleans_every_cell_below_d_max_and_repeats_with_its_seed():
    setup = EpisodeSetup("replanning", SPOTS, particles=100)
    first = run_episode(setup, np.random.default_rng(11))
    assert first.finished and first.success, first
    assert max(first.dirt_left) <= setup.d_max and first.quantile_ok and first.path_changes >= 1
    assert first.mean_pose_error_m < 0.05 and first.bumps == 0
    again = run_episode(setup, np.random.default_rng(11))
    assert again.route == first.route and again.dirt_left == first.dirt_left
    assert again.distance_m == first.distance_m and again.path_changes == first.path_changes


def test_random_bounce_stops_at_its_budget_and_an_unknown_strategy_is_refused():
    bounce = run_episode(EpisodeSetup("random_bounce", SPOTS, budget_s=30.0), np.random.default_rng(2))
    assert bounce.finished and 30.0 <= bounce.time_s < 30.1 and np.isnan(bounce.belief_left).all()
    with pytest.raises(ValueError, match="strategy must be one of"):
        EpisodeSetup("spiral", SPOTS)


def test_fig_7_7_runs_two_filters_on_one_drive():
    """compare_without_dirt: a second filter on the same readings (without the dirt sensor), one error of each most
    likely particle per filter step; steer_on_truth drives the planned route itself; the narrow scan localises."""
    from dirt_aided_localisation import XTION
    setup = EpisodeSetup("no_replanning", SPOTS, particles=100, scan=XTION, steer_on_truth=True,
                         compare_without_dirt=True)
    result = run_episode(setup, np.random.default_rng(4))
    steps = round(result.time_s / setup.filter_period_s)
    assert abs(len(result.most_likely_errors) - steps) <= 1
    assert len(result.most_likely_errors_without_dirt) == len(result.most_likely_errors)
    assert max(result.most_likely_errors) < 0.3 and max(result.most_likely_errors_without_dirt) < 0.3
    assert result.most_likely_errors != result.most_likely_errors_without_dirt     # two filters, not one twice
    plain = run_episode(EpisodeSetup("no_replanning", SPOTS, particles=100), np.random.default_rng(4))
    assert plain.most_likely_errors and not plain.most_likely_errors_without_dirt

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

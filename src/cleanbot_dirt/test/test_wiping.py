"""The learned effect of wiping and the choice of cells (thesis Sec. 5.1.1, 5.1.4, 5.1.5) on hand-made tables."""
import numpy as np
import pytest

from cleanbot_dirt.wiping_policy import (
    THESIS_STOP_CHANGE,
    delta_decrease,
    expected_cleanable_cells,
    expected_wipe_rewards,
    greedy_wiping_plan,
    learning_cells,
    optimal_wiping_values,
    state_code,
    sweeping_order,
)
from cleanbot_dirt.wiping_transitions import THESIS_BETA, TransitionCounts, load_transitions, save_transitions

# Fig. 5.5a: orange paint (class 0) goes to white with 0.93, white (class 1) stays white with 0.99.
FIG_5_5A = np.array([[0.07, 0.93], [0.01, 0.99]])


def test_the_estimate_and_its_variance_follow_eq_5_8_and_5_9_on_hand_made_counts():
    counts = TransitionCounts(np.array([[3.0, 7.0], [1.0, 99.0]]), prior_count=0.5)
    assert np.allclose(counts.estimate(), [[0.3, 0.7], [0.01, 0.99]])                      # Eq. 5.8
    assert np.allclose(counts.variance(), [[0.21 / 9, 0.21 / 9], [0.0099 / 99, 0.0099 / 99]])  # Eq. 5.9
    # Eq. 5.10: 0.21 / 9 = 0.023 is above beta = 0.01, so class 0 is not learned yet, class 1 is.
    assert not counts.has_converged(THESIS_BETA) and list(counts.unconverged_classes(THESIS_BETA)) == [0]
    assert counts.has_converged(0.03)


def test_learning_starts_uniform_and_converges_once_a_wiped_cell_has_been_seen():
    counts = TransitionCounts.uniform(2)
    assert np.allclose(counts.estimate(), 0.5) and np.all(np.isinf(counts.variance()))   # a row of one count
    # One 4 cm cell of paint seen as 150 pixels: 140 went white, 10 stayed orange; the white around it stayed.
    before = np.r_[np.zeros(150, int), np.ones(200, int)]
    after = np.r_[np.ones(140, int), np.zeros(10, int), np.ones(199, int), 0]
    learned = counts.observed(before, after)
    assert learned.estimate()[0, 1] == pytest.approx(140.5 / 151) and learned.has_converged()
    assert np.allclose(learned.observed_pixels(), [150, 200])
    assert np.array_equal(counts.counts, np.full((2, 2), 0.5))       # the input is left as it was


@pytest.mark.parametrize("before, after, words", [
    (np.zeros(3, int), np.zeros(2, int), "paired"),
    (np.array([0, 2]), np.array([0, 1]), "0..1"),
    (np.array([0.0, 1.0]), np.array([0, 1]), "integers"),
    (np.array([-1, 0]), np.array([0, 1]), "0..1"),
])
def test_unpaired_or_foreign_labels_are_refused(before, after, words):
    with pytest.raises(ValueError, match=words):
        TransitionCounts.uniform(2).observed(before, after)


def test_a_saved_matrix_loads_as_it_was_and_a_foreign_file_is_refused(tmp_path):
    counts = TransitionCounts(np.array([[3.0, 7.0], [1.0, 99.0]]), 0.5)
    colours = np.array([[60.0, 40.0, 60.0], [95.0, 0.0, 2.0]])
    save_transitions(tmp_path / "table.npz", counts, colours)
    loaded, loaded_colours = load_transitions(tmp_path / "table.npz")
    assert np.array_equal(loaded.counts, counts.counts) and np.array_equal(loaded_colours, colours)
    (tmp_path / "other.npz").write_text("not a matrix")
    with pytest.raises(ValueError, match="other.npz: not a saved transition matrix"):
        load_transitions(tmp_path / "other.npz")


def test_eq_5_5_trades_the_expected_change_against_the_travel():
    cells = np.array([[0.0, 0.0, 0.0], [0.04, 0.0, 0.0], [0.40, 0.0, 0.0]])
    distributions = np.array([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])     # white, half painted, painted
    change = np.array([0.01, 0.5 * 0.93 + 0.5 * 0.01, 0.93])
    rewards = expected_wipe_rewards(distributions, FIG_5_5A, cells, tool_xyz=cells[0], alpha=0.5)
    assert np.allclose(rewards, 0.5 * change - 0.5 * np.array([0.0, 0.04, 0.40]))
    assert np.argmax(rewards) == 2                                     # 0.93 is worth 0.4 m of travel
    assert np.argmax(expected_wipe_rewards(distributions, FIG_5_5A, cells, cells[0], alpha=0.3)) == 1
    with pytest.raises(ValueError, match="sum to 1"):
        expected_wipe_rewards(distributions * 2, FIG_5_5A, cells, cells[0])


def test_the_greedy_plan_wipes_the_paint_nearest_first_and_stops_when_wiping_is_not_worth_it():
    # A row of ten 4 cm cells, paint on cells 2, 3 and 7; the tool above cell 0.
    cells = np.c_[0.04 * np.arange(10), np.zeros(10), np.zeros(10)]
    distributions = np.tile([0.0, 1.0], (10, 1))
    distributions[[2, 3, 7]] = [0.9, 0.1]
    plan = greedy_wiping_plan(distributions, FIG_5_5A, cells, cells[0], alpha=0.5)
    assert plan.cells[:3] == (2, 3, 7)
    # A second pass of the painted cells still lowers delta by 0.046 each (their 6 % left), a third by 0.003.
    assert plan.cells == (2, 3, 7, 7, 3, 2) and "no wipe lowers" in plan.stop_reason
    assert np.all(delta_decrease(plan.expected_after, FIG_5_5A) < THESIS_STOP_CHANGE)
    assert plan.delta_after < plan.delta_before == pytest.approx(expected_cleanable_cells(distributions, FIG_5_5A))
    # A clean table plans nothing; the stop rule ends every plan, also one that learned nothing can be wiped off.
    assert greedy_wiping_plan(np.tile([0.0, 1.0], (10, 1)), FIG_5_5A, cells, cells[0]).cells == ()
    assert greedy_wiping_plan(distributions, np.eye(2), cells, cells[0]).cells == ()
    noisy = greedy_wiping_plan(distributions, np.array([[0.5, 0.5], [0.5, 0.5]]), cells, cells[0], max_steps=50)
    assert len(noisy.cells) <= 50


def test_value_iteration_and_the_greedy_choice_agree_where_travel_does_not_matter():
    # Three cells, K = 2, alpha = 1: the best wipe is always a painted cell, and greedy takes one.
    cells = np.c_[0.04 * np.arange(3), np.zeros(3), np.zeros(3)]
    solved = optimal_wiping_values(FIG_5_5A, cells, alpha=1.0, gamma=0.9)
    for classes in np.ndindex(2, 2, 2):
        code = state_code(classes, 2)
        one_hot = np.eye(2)[list(classes)]
        for x in range(3):
            greedy = int(np.argmax(expected_wipe_rewards(one_hot, FIG_5_5A, cells, cells[x], alpha=1.0)))
            assert solved.q[x, code, greedy] == pytest.approx(solved.values[x, code], abs=1e-9)
    # The value of an all-painted table from a painted cell is the discounted sum of the changes to come.
    assert solved.values[0, state_code((0, 0, 0), 2)] > solved.values[0, state_code((1, 1, 1), 2)]


def test_value_iteration_refuses_a_table_beyond_a_toy():
    with pytest.raises(ValueError, match="toy tables"):
        optimal_wiping_values(FIG_5_5A, np.zeros((12, 3)))


def test_learning_takes_the_cell_with_most_pixels_of_each_unlearned_class_and_sweeping_visits_every_cell():
    pixels = np.array([[10, 140], [150, 0], [90, 60], [0, 150]])
    assert learning_cells(pixels, classes=[0, 1]) == [1, 3]
    assert learning_cells(pixels, classes=[0], exclude=[1]) == [2]
    assert learning_cells(np.array([[0, 150]]), classes=[0]) == []        # no paint seen: nothing to learn from
    order = sweeping_order(2, 3)
    assert order == [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (1, 0)]


def test_the_stop_rule_ends_the_greedy_plan_on_any_learned_matrix_and_table():
    """Random P-hats (rows from a Dirichlet, sparse and dense) and random tables of 5-60 cells: every plan ends by
    the stop rule (never by its step limit), no cell wiped much more often than a few times."""
    rng = np.random.default_rng(0)
    for _ in range(300):
        k, cells = int(rng.integers(2, 5)), int(rng.integers(5, 60))
        transition = rng.dirichlet(np.full(k, 0.5), size=k)
        distributions = rng.dirichlet(np.full(k, 0.3), size=cells)
        plan = greedy_wiping_plan(distributions, transition, rng.uniform(0.0, 0.5, (cells, 3)), np.zeros(3))
        assert plan.stop_reason.startswith("no wipe lowers"), plan.stop_reason
        assert len(plan.cells) <= 5 * cells and plan.delta_after <= plan.delta_before + 1e-9

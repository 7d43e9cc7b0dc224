import numpy as np
import pytest

from cleanbot_dirt.poisson_dirt_map import PoissonDirtMap
from cleanbot_models.grid import GridGeometry


def _traverse(dirt_map, rng, true_rate, stamp):
    """Clean every cell once at `stamp`, with a sensor count drawn for each cell's dirt since its last cleaning."""
    rows, cols = np.indices(dirt_map.grid.shape)
    since = np.where(np.isfinite(dirt_map.last_cleaned_s), dirt_map.last_cleaned_s, stamp - 50.0)
    counts = rng.poisson(true_rate * (stamp - since))
    for r, c, z in zip(rows.ravel(), cols.ravel(), counts.ravel()):
        dirt_map.observe([r], [c], [1.0], float(z), stamp)
    return dirt_map.end_traversal()


def test_eq_6_6_recovers_the_rates_with_irregular_intervals():
    rng = np.random.default_rng(3)
    grid = GridGeometry(0.5, 6, 4)
    true_rate = rng.uniform(0.05, 2.0, grid.shape)
    dirt_map = PoissonDirtMap(grid)
    stamp = 0.0
    for _ in range(200):
        stamp += rng.uniform(5.0, 30.0)
        _traverse(dirt_map, rng, true_rate, stamp)
    estimate = dirt_map.rate_per_s()
    assert np.allclose(estimate, true_rate, rtol=0.1)


def test_the_first_cleaning_only_starts_the_clock():
    dirt_map = PoissonDirtMap(GridGeometry(1.0, 2, 1))
    dirt_map.observe([0], [0], [1.0], 500.0, 10.0)  # dirt of unknown history
    assert dirt_map.end_traversal() == 0
    assert dirt_map.rate_per_s()[0, 0] == dirt_map.epsilon_rate_per_s
    dirt_map.observe([0], [0], [1.0], 6.0, 13.0)
    assert dirt_map.end_traversal() == 1
    assert dirt_map.rate_per_s()[0, 0] == pytest.approx(2.0)
    assert dirt_map.expected_dirt(now_s=18.0)[0, 0] == pytest.approx(10.0)  # Eq. 6.3: 2 * (18 - 13)


def test_a_count_over_several_cells_is_shared_by_covered_fraction():
    dirt_map = PoissonDirtMap(GridGeometry(1.0, 2, 1))
    dirt_map.observe([0, 0], [0, 1], [1.0, 1.0], 0.0, 0.0)
    dirt_map.end_traversal()
    dirt_map.observe([0, 0], [0, 1], [1.0, 0.5], 30.0, 10.0)
    dirt_map.end_traversal(min_coverage=0.5)
    assert dirt_map.dirt_sum[0].tolist() == pytest.approx([20.0, 10.0])


def test_cells_covered_too_little_are_not_cleaned():
    dirt_map = PoissonDirtMap(GridGeometry(1.0, 1, 1))
    dirt_map.observe([0], [0], [0.2], 3.0, 1.0)
    dirt_map.end_traversal(min_coverage=0.5)
    assert np.isnan(dirt_map.last_cleaned_s[0, 0])


@pytest.mark.parametrize("count", [-1.0, np.nan])
def test_bad_counts_are_rejected(count):
    with pytest.raises(ValueError):
        PoissonDirtMap(GridGeometry(1.0, 1, 1)).observe([0], [0], [1.0], count, 0.0)


def test_saved_map_loads_back_identically(tmp_path):
    rng = np.random.default_rng(0)
    dirt_map = PoissonDirtMap(GridGeometry(0.25, 3, 2, -1.0, 2.0))
    for stamp in (10.0, 25.0, 40.0):
        _traverse(dirt_map, rng, 0.3, stamp)
    dirt_map.save(tmp_path / "map.npz")
    loaded = PoissonDirtMap.load(tmp_path / "map.npz")
    assert loaded.grid == dirt_map.grid
    assert np.array_equal(loaded.rate_per_s(), dirt_map.rate_per_s())


def test_an_unreadable_map_file_is_a_clear_error(tmp_path):
    (tmp_path / "broken.npz").write_bytes(b"not a map")
    with pytest.raises(ValueError, match="cannot be read"):
        PoissonDirtMap.load(tmp_path / "broken.npz")


def test_a_loaded_map_goes_on_learning_from_the_clocks_of_the_previous_run(tmp_path):
    """Eq. 6.6 across runs: run 2's first cleaning of a cell is a sample whose interval reaches back to run 1's."""
    grid = GridGeometry(1.0, 2, 1)
    first_run = PoissonDirtMap(grid)
    first_run.observe([0, 0], [0, 1], [1.0, 1.0], 40.0, 100.0)     # dirt of unknown history: clocks start
    assert first_run.end_traversal() == 0
    first_run.save(tmp_path / "map.npz")

    second_run = PoissonDirtMap.load(tmp_path / "map.npz")
    assert second_run.last_cleaned_s.tolist() == [[100.0, 100.0]] and second_run.time_s == 100.0
    second_run.observe([0], [0], [1.0], 12.0, 400.0)                # 300 s later, in the next run
    assert second_run.end_traversal() == 1
    assert second_run.rate_per_s()[0, 0] == pytest.approx(12.0 / 300.0)
    second_run.save(tmp_path / "map.npz")

    third_run = PoissonDirtMap.load(tmp_path / "map.npz")
    third_run.observe([0], [0], [1.0], 3.0, 500.0)
    third_run.end_traversal()
    assert third_run.sample_count.tolist() == [[2, 0]]
    assert third_run.rate_per_s()[0, 0] == pytest.approx((12.0 + 3.0) / (300.0 + 100.0))   # both runs' samples


def test_restarting_the_clocks_keeps_the_rates():
    dirt_map = PoissonDirtMap(GridGeometry(1.0, 1, 1))
    for count, stamp in ((5.0, 10.0), (4.0, 12.0)):
        dirt_map.observe([0], [0], [1.0], count, stamp)
        dirt_map.end_traversal()
    dirt_map.restart_clocks()
    assert np.isnan(dirt_map.last_cleaned_s[0, 0]) and dirt_map.rate_per_s()[0, 0] == pytest.approx(2.0)


def test_a_map_file_with_impossible_values_is_a_clear_error(tmp_path):
    dirt_map = PoissonDirtMap(GridGeometry(1.0, 2, 1))
    dirt_map.exposure_s[0, 1] = -5.0
    dirt_map.save(tmp_path / "bad.npz")
    with pytest.raises(ValueError, match="exposure_s holds negative"):
        PoissonDirtMap.load(tmp_path / "bad.npz")


def test_the_rviz_view_scales_the_expected_dirt_to_0_100_and_marks_unseen_cells_unknown():
    from cleanbot_dirt.convert import dirt_view_cells, dirt_view_msg

    dirt_map = PoissonDirtMap(GridGeometry(1.0, 4, 1))
    for count, stamp in ((0.0, 10.0), (20.0, 30.0)):        # cell 0: 1 particle/s; cell 1 cleaned, nothing seen
        dirt_map.observe([0, 0], [0, 1], [1.0, 1.0], count, stamp, [1.0, 0.0])
        dirt_map.end_traversal()
    dirt_map.observe([0], [2], [0.3], 0.0, 35.0)               # cell 2 touched in this traversal; cell 3 never
    assert dirt_map.seen().tolist() == [[True, True, True, False]]
    expected = dirt_map.expected_dirt(40.0, 0.0)               # 10 particles in cell 0 since 30 s
    assert dirt_view_cells(expected, dirt_map.seen(), 0.0).tolist() == [[100, 0, 0, -1]]   # by the maximum
    assert dirt_view_cells(expected, dirt_map.seen(), 40.0).tolist() == [[25, 0, 0, -1]]
    assert dirt_view_cells(expected, dirt_map.seen(), 5.0).tolist() == [[100, 0, 0, -1]]   # saturates
    assert dirt_view_cells(np.zeros((1, 4)), dirt_map.seen(), 0.0).tolist() == [[0, 0, 0, -1]]
    msg = dirt_view_msg(dirt_map, 40.0, 0.0, "map", 40.0)
    assert list(msg.data) == [25, 0, 0, -1] and msg.header.frame_id == "map" and msg.info.width == 4


def test_a_map_file_that_is_no_archive_says_so_without_suggesting_pickles(tmp_path):
    (tmp_path / "text.npz").write_text("a dirt map, honestly")
    with pytest.raises(ValueError, match="is not a .npz archive") as raised:
        PoissonDirtMap.load(tmp_path / "text.npz")
    assert "pickle" not in str(raised.value)

import numpy as np
import pytest

from cleanbot_models.cleaning_unit import CleaningUnit, cells_under_unit, covered_fraction
from cleanbot_models.grid import GridGeometry

GRID = GridGeometry(0.10, 40, 30)


def test_swept_area_of_a_straight_pass_equals_width_times_length():
    unit = CleaningUnit(width_m=0.30, depth_m=0.05)
    rows, cols, fractions = covered_fraction(GRID, unit, [(0.5, 1.5, 0.0), (2.5, 1.5, 0.0)], samples_per_axis=10)
    area = fractions.sum() * GRID.resolution_m**2
    assert area == pytest.approx(0.30 * (2.0 + 0.05), rel=0.02)
    # Cells in the middle of the swath are covered entirely, cells beside it not at all.
    middle = fractions[(rows == 15) & (cols == 15)]
    assert middle.size == 1 and middle[0] == 1.0
    assert not np.any(rows >= 17) and not np.any(rows <= 12)


def test_a_polyline_counts_overlapping_segments_once():
    unit = CleaningUnit(width_m=0.30, depth_m=0.05)
    there_and_back = [(1.0, 1.5, 0.0), (2.0, 1.5, 0.0), (1.0, 1.5, np.pi)]
    _, _, once = covered_fraction(GRID, unit, there_and_back[:2])
    _, _, twice = covered_fraction(GRID, unit, there_and_back)
    assert twice.max() <= 1.0
    assert twice.sum() == pytest.approx(once.sum(), rel=0.05)


def test_a_pass_outside_the_grid_touches_nothing():
    rows, _, _ = covered_fraction(GRID, CleaningUnit(), [(-5.0, -5.0, 0.0), (-4.0, -5.0, 0.0)])
    assert rows.size == 0


@pytest.mark.parametrize("poses", [[(0, 0, 0)], [(0, 0, 0), (np.nan, 0, 0)]])
def test_bad_poses_are_rejected(poses):
    with pytest.raises(ValueError):
        covered_fraction(GRID, CleaningUnit(), poses)


def test_grid_rejects_non_positive_resolution():
    with pytest.raises(ValueError):
        GridGeometry(0.0, 10, 10)


def test_newly_covered_area_of_many_small_steps_adds_up_to_one_pass():
    unit = CleaningUnit(width_m=0.30, depth_m=0.05)
    xs = np.linspace(0.5, 2.5, 301)
    total = np.zeros(GRID.shape)
    for a, b in zip(xs, xs[1:]):
        rows, cols, fractions = covered_fraction(GRID, unit, [(a, 1.5, 0.0), (b, 1.5, 0.0)], samples_per_axis=10,
                                                 newly_covered=True)
        total[rows, cols] += fractions
    # Every point of the swath passes under the unit's front edge exactly once.
    assert total[14:16, 7:24].min() == pytest.approx(1.0, abs=0.05)
    assert total.max() <= 1.05


@pytest.mark.parametrize("steps", [8, 50, 200])
def test_a_turn_on_the_spot_sweeps_the_disc_of_the_unit_once_however_it_is_stepped(steps):
    # Half a turn of a bar centred on the base sweeps the disc of half its width (the bar reaches both sides); a
    # step's newly covered area used to be only the fan up to its mean heading, so a finely stepped turn (the
    # simulator's 50 Hz) swept about half of it and a coarsely stepped one (the filter's 10 Hz) more.
    unit = CleaningUnit(width_m=0.30, depth_m=0.05)
    yaws = np.linspace(0.0, np.pi, steps + 1)
    total = 0.0
    for a, b in zip(yaws, yaws[1:]):
        _, _, fractions = covered_fraction(GRID, unit, [(2.0, 1.5, a), (2.0, 1.5, b)], samples_per_axis=10,
                                           newly_covered=True)
        total += fractions.sum() * GRID.resolution_m**2
    # (the bar under the unit at the start is covered again as the turn ends: the same rectangle, turned by pi)
    assert total == pytest.approx(np.pi * 0.15**2, rel=0.05)


def test_the_unit_is_over_a_cell_exactly_while_any_part_of_it_overlaps():
    """A unit turning on the spot 1.5 cm beside a cell's edge never leaves it (its half depth is 2.5 cm), though at
    some headings it covers none of the cell's 4 x 4 area samples; 3 cm beyond its half width it is over no cell."""
    grid = GridGeometry(0.1, 3, 3)
    unit = CleaningUnit()
    headings = np.linspace(-np.pi, np.pi, 181)
    poses = np.column_stack([np.full(181, 0.15), np.full(181, 0.085), headings])   # 1.5 cm below cell (1, 1)
    assert cells_under_unit(grid, unit, poses, [1], [1]).all()
    sampled = [(1, 1) in set(zip(*covered_fraction(grid, unit, [p, p])[:2])) for p in poses]
    assert not all(sampled)                 # what area samples said: the unit left the cell between its sweeps
    far = cells_under_unit(grid, unit, [(0.15, -0.3 - 0.03, np.pi / 2)], [0, 1, 2], [1, 1, 1])
    assert not far.any()
    # Rotated squares and rectangles: agrees with dense sampling wherever the overlap is not a sliver.
    rng = np.random.default_rng(3)
    poses = np.column_stack([rng.uniform(-0.1, 0.4, 400), rng.uniform(-0.1, 0.4, 400), rng.uniform(-np.pi, np.pi, 400)])
    exact = cells_under_unit(grid, unit, poses, [1], [1])[:, 0]
    fine = np.array([(1, 1) in set(zip(*covered_fraction(grid, unit, [p, p], samples_per_axis=40)[:2]))
                     for p in poses])
    assert (exact | ~fine).all() and (exact != fine).mean() < 0.03   # exact never misses what samples see

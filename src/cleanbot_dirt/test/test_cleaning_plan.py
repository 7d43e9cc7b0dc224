"""Cleaning runs on the floor: tours from the dock through dirt-map cells, and the policies of Sec. 6.2 planned on
them (bounded dirt, bounded time, the user's weights), with the requests a planner must refuse; the replanning of
Sec. 7.2.2 on the same floor (the replanner names exactly the cells of the quantile rule among those no particle
holds, changes the route only when the policy names a cell the route no longer visits, and a replanned route runs
from the robot to the dock)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from cleanbot_dirt.cleaning_plan import (
    CleaningRequest,
    PlanningError,
    WeightedRegion,
    plan_cleaning,
    weights_from_regions,
)
from cleanbot_dirt.cleaning_tours import CleaningTourPlanner
from cleanbot_dirt.floor_paths import FloorRoadmap, UnreachableError
from cleanbot_dirt.replanning import AWAY_M, Replanner
from cleanbot_models.grid import GridGeometry

RES = 0.05
DIRT = GridGeometry(0.10, 40, 30)   # a 4 m x 3 m floor in 0.10 m dirt cells
DOCK = (0.5, 0.5)
SPEED = 0.5


def _apartment(closet: bool = False):
    """4 m x 3 m, walls one cell thick, a wall at x = 2 with a doorway at y 1.8-2.6; with closet, a walled-off
    square in the east room that no door leads into."""
    geometry = GridGeometry.covering(0.0, 0.0, 4.0, 3.0, RES)
    cells = np.zeros(geometry.shape, np.int8)
    cells[[0, -1], :] = 100
    cells[:, [0, -1]] = 100
    xs, ys = geometry.cell_centres()
    cells[(np.abs(xs - 2.0) < RES / 2 + 1e-9) & ~((ys > 1.8) & (ys < 2.6))] = 100
    if closet:
        square = np.maximum(np.abs(xs - 3.2), np.abs(ys - 0.8))   # distance from (3.2, 0.8) in the max norm
        cells[(square < 0.6) & (square > 0.55)] = 100
    return FloorRoadmap(cells, geometry, robot_radius_m=0.17)


def _planner(closet: bool = False, dock=DOCK) -> CleaningTourPlanner:
    return CleaningTourPlanner(_apartment(closet), DIRT, dock, SPEED)


def _cell_xy(cell):
    return np.array([DIRT.origin_x_m + (cell[1] + 0.5) * DIRT.resolution_m,
                     DIRT.origin_y_m + (cell[0] + 0.5) * DIRT.resolution_m])


def test_a_tour_visits_every_cell_once_from_the_dock_and_back():
    planner = _planner()
    cells = [(5, 5), (25, 35), (10, 30), (20, 10), (5, 35)]
    tour = planner.tour(cells)
    assert sorted(tour.cells) == sorted(cells)
    route = tour.route_xy
    assert np.allclose(route[0], route[-1]) and np.linalg.norm(route[0] - DOCK) < 0.1
    legs = np.linalg.norm(np.diff(route, axis=0), axis=1).sum()
    assert legs == pytest.approx(tour.length_m, rel=1e-6)
    assert tour.duration_s == pytest.approx(tour.length_m / SPEED)
    for cell in cells:   # the route passes over every cell (within the unit's half width)
        dense = np.vstack([np.linspace(a, b, 50) for a, b in zip(route[:-1], route[1:])])
        assert np.min(np.linalg.norm(dense - _cell_xy(cell), axis=1)) <= planner.reach_m + RES
    # the east room is only reached through the doorway
    assert route[:, 1].max() > 1.8


def test_cells_visited_at_one_place_are_one_stop_of_the_tour():
    # Dirt cells of 0.025 m on the 0.05 m roadmap: two neighbours are visited at one roadmap node, and the tour
    # through both is the tour through one of them.
    fine = GridGeometry(0.025, 160, 120)
    planner, other = (CleaningTourPlanner(_apartment(), fine, DOCK, SPEED) for _ in range(2))
    pair, far = [(40, 40), (40, 41)], (100, 140)
    assert planner.node_of_cell(pair[0]) == planner.node_of_cell(pair[1]) is not None
    both, one = planner.tour(pair + [far]), other.tour([pair[0], far])
    assert sorted(both.cells) == sorted(pair + [far])
    assert both.length_m == pytest.approx(one.length_m)
    at_dock = [(20, 20), (20, 21)]      # (0.5125, 0.5125) and (0.5375, 0.5125): the dock's own place
    assert planner.tour(at_dock).length_m == 0.0 and sorted(planner.tour(at_dock).cells) == at_dock


def test_an_empty_tour_stays_at_the_dock():
    tour = _planner().tour([])
    assert tour.cells == () and tour.length_m == 0.0 and tour.duration_s == 0.0


def test_cells_inside_walls_or_walled_off_are_unreachable_and_a_dock_in_a_wall_is_refused():
    planner = _planner(closet=True)
    ok, not_ok = planner.reachable([(5, 5), (8, 32), (0, 0), (15, 19)])
    assert ok == [(5, 5)] and not_ok == [(8, 32), (0, 0), (15, 19)]   # inside the closet, a corner wall, the wall
    with pytest.raises(UnreachableError, match="cannot be reached"):
        planner.tour([(8, 32)])
    with pytest.raises(UnreachableError, match="the dock is not a place"):
        _planner(dock=(2.0, 1.0))


def _dirt(lam_west=1.0, lam_east=8.0):
    expected = np.zeros(DIRT.shape)
    xs, _ = DIRT.cell_centres()
    expected[:, :] = np.where(xs < 2.0, lam_west, lam_east)
    return expected, expected / 3600.0


def test_bounded_dirt_cleans_the_cells_whose_quantile_exceeds_d_max_as_in_fig_6_3():
    # Fig. 6.3a/b: at 95 %, cells of lambda <= 5 stay below 9 and cells of lambda <= 9 below 14.
    expected = np.full(DIRT.shape, 5.0)
    expected[12:16, 25:35] = 5.5      # Poisson(5.5)'s 95 % quantile is 10 > 9
    plan = plan_cleaning(CleaningRequest("bounded_dirt", d_max=9), expected, expected / 3600, _planner())
    assert sorted(plan.tour.cells) == [(r, c) for r in range(12, 16) for c in range(25, 35)]
    assert plan.highest_left == pytest.approx(5.0)
    expected[:] = 9.0
    plan = plan_cleaning(CleaningRequest("bounded_dirt", d_max=14), expected, expected / 3600, _planner())
    assert plan.tour.cells == ()


def test_bounded_dirt_leaves_out_unreachable_cells_and_says_so():
    expected, rate = _dirt(0.0, 0.0)
    expected[5:10, 30:35] = 20.0     # inside the closet
    expected[20, 10] = 20.0
    plan = plan_cleaning(CleaningRequest("bounded_dirt", d_max=5), expected, rate, _planner(closet=True))
    assert plan.tour.cells == ((20, 10),) and len(plan.unreachable) == 25
    assert "25 unreachable" in plan.message
    expected[20, 10] = 0.0
    with pytest.raises(PlanningError, match="none of the 25 cells above d_max 5 can be reached"):
        plan_cleaning(CleaningRequest("bounded_dirt", d_max=5), expected, rate, _planner(closet=True))


def test_bounded_time_stays_under_tau_max_and_cleans_more_as_it_grows():
    rng = np.random.default_rng(3)
    expected = rng.exponential(3.0, DIRT.shape)
    planner = _planner()
    counts, left = [], []
    for tau in (15.0, 30.0, 60.0):
        plan = plan_cleaning(CleaningRequest("bounded_time", tau_max_s=tau), expected, expected / 3600, planner)
        assert plan.tour.duration_s < tau
        counts.append(len(plan.tour.cells))
        left.append(plan.highest_left)
    assert counts == sorted(counts) and counts[0] < counts[-1]
    assert left == sorted(left, reverse=True) and left[-1] < left[0]
    # the cells it takes are the dirtiest ones: none left behind is dirtier than one taken
    taken = [expected[c] for c in plan.tour.cells]
    assert min(taken) >= plan.highest_left - 1e-12


def test_weights_change_the_plan_as_in_fig_6_3c_and_f():
    expected = np.full(DIRT.shape, 4.0)
    region = WeightedRegion(0.5, 1.5, 1.5, 2.5, 3.0)            # 300 % in the west room's north part
    weights = weights_from_regions(DIRT, [region])
    xs, ys = DIRT.cell_centres()
    inside = (xs >= 0.5) & (xs <= 1.5) & (ys >= 1.5) & (ys <= 2.5)
    assert weights[inside].tolist() == [3.0] * int(inside.sum()) and (weights[~inside] == 1.0).all()
    planner = _planner()
    plain = plan_cleaning(CleaningRequest("bounded_dirt", d_max=9), expected, expected / 3600, planner)
    weighted = plan_cleaning(CleaningRequest("bounded_dirt", d_max=9, weights=weights), expected, expected / 3600,
                             planner)
    assert plain.tour.cells == ()   # Poisson(4): 95 % quantile 8 <= 9
    assert sorted(weighted.tour.cells) == sorted(map(tuple, np.argwhere(inside).tolist()))   # 3 x 8 = 24 > 9
    expected = np.random.default_rng(0).uniform(3.0, 4.0, DIRT.shape)
    timed = [plan_cleaning(CleaningRequest("bounded_time", tau_max_s=40.0, weights=w), expected, expected / 3600,
                           planner).tour.cells for w in (None, weights)]
    # Fig. 6.3f: with the weights the run takes every cell of the rectangle first (3 x 3..4 > any 4 outside)
    assert sum(inside[c] for c in timed[0]) < inside.sum() <= len(timed[1])
    assert set(map(tuple, np.argwhere(inside).tolist())) <= set(timed[1])


def test_requests_that_cannot_be_planned_are_refused_with_their_reason():
    expected, rate = _dirt()
    planner = _planner()
    for request, reason in [
        (CleaningRequest("bounded_dirt", d_max=-1.0), "d_max must be a non-negative"),
        (CleaningRequest("bounded_dirt", d_max=3.0, confidence=1.0), r"confidence 1 - delta must lie in \(0, 1\)"),
        (CleaningRequest("bounded_dirt", d_max=3.0, confidence=0.0), r"must lie in \(0, 1\)"),
        (CleaningRequest("bounded_time", tau_max_s=0.0), "tau_max must be a positive"),
        (CleaningRequest("bounded_time", tau_max_s=1.0), "shorter than the way to the dirtiest reachable cell"),
        (CleaningRequest("bounded_dirt", d_max=3.0, weights=np.ones((3, 4))), "12 weights for a dirt map of 40 x 30"),
        (CleaningRequest("bounded_dirt", d_max=3.0, weights=-np.ones(DIRT.shape)), "finite and non-negative"),
        (CleaningRequest("vacuum_everything"), "unknown policy"),
    ]:
        with pytest.raises(PlanningError, match=reason):
            plan_cleaning(request, expected, rate, planner)
    with pytest.raises(PlanningError, match="expected dirt must be"):
        plan_cleaning(CleaningRequest("bounded_dirt", d_max=3.0), np.full(DIRT.shape, np.nan), rate, planner)
    with pytest.raises(PlanningError, match="no cell has any expected dirt"):
        plan_cleaning(CleaningRequest("bounded_time", tau_max_s=60.0), np.zeros(DIRT.shape), rate, planner)
    with pytest.raises(PlanningError, match="max > min"):
        weights_from_regions(DIRT, [WeightedRegion(2.0, 0.0, 1.0, 1.0, 3.0)])


# --- replanning (Sec. 7.2.2) on the same floor ----------------------------------------------------------------
REPLAN_D_MAX, REPLAN_CONFIDENCE = 5.0, 0.99


def _belief(dirty=((5, 30, 12.0), (20, 35, 9.0), (25, 10, 15.0))):
    belief = np.full(DIRT.shape, 0.5)
    for row, col, value in dirty:
        belief[row, col] = value
    return belief


def test_the_policy_is_the_quantile_rule_over_the_cells_no_particle_holds():
    replanner = Replanner(_planner(), REPLAN_D_MAX, REPLAN_CONFIDENCE)
    rng = np.random.default_rng(0)
    belief = rng.exponential(1.5, DIRT.shape)
    held = np.zeros(DIRT.shape, bool)
    held[10:14, 5:9] = True
    cells, unreachable = replanner.policy(belief, held)
    above = stats.poisson.ppf(REPLAN_CONFIDENCE, belief) > REPLAN_D_MAX
    expected = {(int(r), int(c)) for r, c in zip(*np.nonzero(above & ~held))}
    assert set(cells) | set(unreachable) == expected and len(expected) > 10
    assert all(replanner.tours.node_of_cell(c) is None for c in unreachable)
    # held cells given as row-major indices: the same policy
    assert replanner.policy(belief, np.flatnonzero(held))[0] == cells


def test_a_route_changes_only_when_the_policy_names_a_cell_the_route_no_longer_visits():
    replanner = Replanner(_planner(), REPLAN_D_MAX, REPLAN_CONFIDENCE)
    first = replanner.start(_belief())
    assert first.changed and set(first.policy) == {(5, 30), (20, 35), (25, 10)}
    none_held = np.zeros(DIRT.shape, bool)
    # the same dirt a little later: no change, nothing counted
    again = replanner.replan(_belief(), none_held, DOCK)
    assert not again.changed and again.tour is None and replanner.path_changes == 0
    # the robot passed (25, 10) but the filter believes it still dirty: the route must come back to it
    replanner.passed([(25, 10)])
    robot = (1.0, 2.2)
    back = replanner.replan(_belief(), none_held, robot)
    assert back.changed and replanner.path_changes == 1 and set(back.tour.cells) == set(back.policy)
    route = back.tour.route_xy
    assert np.linalg.norm(route[0] - robot) < 0.1 and np.linalg.norm(route[-1] - DOCK) < 0.1
    assert np.linalg.norm(np.diff(route, axis=0), axis=1).sum() == pytest.approx(back.tour.length_m, rel=1e-6)
    # a cleaned belief: the policy is empty, the run is over
    done = replanner.replan(np.zeros(DIRT.shape), none_held, robot)
    assert done.finished and not done.changed


def test_a_cell_being_cleaned_is_left_out_of_the_route_and_judged_by_its_belief():
    replanner = Replanner(_planner(), REPLAN_D_MAX, REPLAN_CONFIDENCE)
    replanner.start(_belief())
    replanner.passed([(5, 30), (20, 35), (25, 10)])
    held = np.zeros(DIRT.shape, bool)
    held[25, 10] = True
    waiting = replanner.replan(_belief(((25, 10, 15.0),)), held, (1.0, 2.2))
    # nothing outside the held cell needs a new route, but the held cell is still above the rule: not over yet
    assert not waiting.changed and not waiting.policy and waiting.held_due == ((25, 10),) and not waiting.finished
    left = replanner.replan(_belief(((25, 10, 15.0),)), np.zeros(DIRT.shape, bool), (1.0, 2.2))
    assert left.changed and left.policy == ((25, 10),)
    # held, and clean by its belief: the run is over although particles still hold the cell (the robot may end
    # its run standing on cells, at the dock)
    clean = replanner.replan(_belief(((25, 10, 0.5),)), held, (1.0, 2.2))
    assert clean.finished and not clean.held_due


def test_bad_replanner_parameters_are_refused():
    with pytest.raises(ValueError, match="d_max"):
        Replanner(_planner(), -1.0, REPLAN_CONFIDENCE)
    with pytest.raises(ValueError, match="confidence"):
        Replanner(_planner(), REPLAN_D_MAX, 1.0)


def test_a_run_can_start_from_the_robot_and_a_forgotten_route_is_solved_again():
    replanner = Replanner(_planner(), REPLAN_D_MAX, REPLAN_CONFIDENCE)
    robot = (1.0, 2.2)
    first = replanner.start(_belief(), robot_xy=robot)
    route = first.tour.route_xy
    assert np.linalg.norm(route[0] - robot) < 0.1 and np.linalg.norm(route[-1] - DOCK) < 0.1
    none_held = np.zeros(DIRT.shape, bool)
    assert not replanner.replan(_belief(), none_held, robot).changed    # the route visits every cell still
    replanner.forget_route()                                            # e.g. a kidnapped, re-initialised robot
    again = replanner.replan(_belief(), none_held, (1.5, 2.0))
    assert again.changed and set(again.tour.cells) == set(first.policy) and replanner.path_changes == 1


def test_a_robot_standing_on_the_only_cells_due_drives_off_them_and_back_to_the_dock():
    replanner = Replanner(_planner(), REPLAN_D_MAX, REPLAN_CONFIDENCE)
    replanner.start(_belief())
    held = np.zeros(DIRT.shape, bool)
    held[25, 10] = True
    dirty = _belief(((25, 10, 15.0),))
    # still on the way: it waits (the cell is being cleaned)
    assert not replanner.replan(dirty, held, DOCK).changed
    # at the route's end, standing on it: off and back
    away = replanner.replan(dirty, held, DOCK, route_done=True)
    assert away.changed and not away.finished and replanner.path_changes == 1
    route = away.tour.route_xy
    assert np.linalg.norm(route - DOCK, axis=1).max() >= AWAY_M - 0.1
    assert np.linalg.norm(route[0] - DOCK) < 0.1 and np.linalg.norm(route[-1] - DOCK) < 0.1
    assert away.tour.length_m == pytest.approx(np.linalg.norm(np.diff(route, axis=0), axis=1).sum(), rel=1e-6)

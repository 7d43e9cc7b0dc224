"""The vacuum simulation's cleaning options without ROS: the dock, p_clean from the scenario or the configuration
(taken at reset), time advanced between traversals, and sensor schedules that do not catch up after a jump."""
from dataclasses import replace

import numpy as np
import pytest

from cleanbot_models.scenario import find_scenario
from cleanbot_sim.laser import ScanGeometry
from cleanbot_sim.nodes.sim_common import Periodic
from cleanbot_sim.vacuum import VacuumConfig, VacuumSimulation


@pytest.fixture
def sim():
    simulation = VacuumSimulation(find_scenario("apartment"), VacuumConfig(), seed=1)
    yield simulation
    simulation.close()


def test_the_dock_is_the_scenarios_and_free_and_p_clean_follows_the_configuration_at_reset(sim):
    assert sim.dock == (0.3, 1.0, 0.0) and not sim.dock_collides
    assert sim.pose == sim.scenario.robot_start                  # the robot starts at its start, not at the dock
    assert sim.p_clean == sim.dirt.p_clean == 0.8                # the scenario's
    sim.config = replace(sim.config, p_clean=1.0)
    assert sim.dirt.p_clean == 0.8                               # the current floor keeps its p_clean ...
    sim.reset()
    assert sim.dirt.p_clean == 1.0                               # ... until the next reset


def test_advancing_time_moves_the_clock_pollutes_and_stops_the_robot(sim):
    sim.set_command(0.3, 0.0)
    for _ in range(20):
        sim.step()
    before_s, specks = sim.time_s, sim.dirt.dirt.sum()
    added = sim.spread_dirt(3600.0, [], [], [])
    assert sim.time_s == pytest.approx(before_s + 3600.0)
    assert added > 0 and sim.dirt.dirt.sum() == specks + added
    x = sim.pose[0]
    sim.step()
    assert sim.velocity == (0.0, 0.0) and sim.pose[0] == x     # an hour later the command is long gone


def test_a_schedule_fires_once_after_a_clock_jump_and_keeps_its_grid():
    periodic = Periodic({"dirt": 0.1}, start={"dirt": 0.1})
    steps = np.round(np.arange(1, 21) * 0.02, 6)
    assert [t for t in steps if periodic.due("dirt", t)] == pytest.approx([0.1, 0.2, 0.3, 0.4])
    after_jump = [t for t in (3600.38, 3600.40, 3600.42, 3600.48, 3600.50) if periodic.due("dirt", t)]
    assert after_jump == [3600.38, 3600.40, 3600.50]


def test_the_xtion_geometry_spans_58_degrees_with_its_end_beams_on_the_edges():
    xtion = ScanGeometry(beams=640, fov_rad=np.radians(58.0), max_range_m=4.0)
    angles = xtion.angles()
    assert len(angles) == 640
    assert np.degrees(angles[[0, -1]]) == pytest.approx([-29.0, 29.0])

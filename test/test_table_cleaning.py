"""One ch. 5 table-cleaning run on the in-process simulated PR2 (benchmarks/table_cleaning.py's SimulatedTable): the
learned policy stops by itself after learning on a few cells, leaves no more paint than sweeping every cell in
fewer wipes; a table out of reach, more classes than colours and an arm that aborts are told, not crashed on."""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from table_cleaning import CAMERA, SimulatedTable, run_policy, table_scenario  # noqa: E402

from cleanbot_coverage.arm_kinematics import Pr2RightArm  # noqa: E402
from cleanbot_dirt.table_cleaning import ArmMotionFailed, TableCleaningParameters, TableOutOfReach, clean_table  # noqa: E402
from cleanbot_sim.manipulation import ManipulationConfig, ManipulationSimulation  # noqa: E402


@pytest.mark.parametrize("name, classes", [("table", 2), ("table_cloth", 3)])
def test_the_learned_policy_stops_by_itself_and_leaves_no_more_paint_than_sweeping(name, classes):
    scenario = table_scenario(name, seed=4)
    learned, truth = run_policy(scenario, "learned", classes, seed=4)
    swept, swept_truth = run_policy(scenario, "sweeping", classes, seed=4)
    assert learned.cell_count == learned.reachable_cells == 132
    assert learned.converged and 1 <= len(learned.learning_cells) <= 4, learned.learning_cells
    assert learned.stop_reason.startswith("the table as seen needs no more wiping"), learned.stop_reason
    assert truth["paint_cells_before"] > 0 and truth["paint_cells_after"] <= swept_truth["paint_cells_after"]
    assert swept.cleaning_steps == 132 and learned.cleaning_steps < swept.cleaning_steps
    if name == "table":     # Table 5.1's set-up; on the cloth the seven spots of paint take about as long as sweeping
        assert 0 < learned.execution_time_s < swept.execution_time_s
    # The learned removal of paint: the class whose cells turn into another one when wiped.
    estimate = learned.transitions.estimate()
    assert estimate.diagonal().min() < 0.2 and np.sort(estimate.diagonal())[1] > 0.9, estimate


def test_a_table_out_of_reach_and_more_classes_than_colours_are_refused_with_the_reason():
    far = table_scenario("table", seed=0)
    far = dataclasses.replace(far, table=dataclasses.replace(far.table, center_xy=(1.0, -0.3)))
    with pytest.raises(TableOutOfReach, match="out of the arm's reach"):
        run_policy(far, "learned", 2, seed=0)
    with pytest.raises(ValueError, match="colour"):
        run_policy(table_scenario("table", seed=0), "learned", 6, seed=0)


class _AbortingOnce(SimulatedTable):
    """The second trajectory is aborted half-way, as an arm controller would on a fault."""

    def __init__(self, sim):
        super().__init__(sim)
        self.calls = 0

    def execute(self, trajectory):
        self.calls += 1
        if self.calls == 2:
            half = dataclasses.replace(trajectory, times_s=trajectory.times_s[:len(trajectory.times_s) // 2],
                                       joints=trajectory.joints[:len(trajectory.joints) // 2])
            super().execute(half)
            raise ArmMotionFailed("aborted: the arm controller stopped mid-way")
        return super().execute(trajectory)


def test_an_arm_motion_that_aborts_mid_way_is_recovered_from_and_the_run_goes_on():
    scenario = table_scenario("table", seed=1)
    sim = ManipulationSimulation(scenario, ManipulationConfig(camera=CAMERA), seed=1)
    try:
        robot = _AbortingOnce(sim)
        arm = Pr2RightArm(scenario.pr2.base_xy_yaw, scenario.pr2.torso_m)
        paint_before = robot.paint_cells()
        report = clean_table(robot, arm, TableCleaningParameters(classes=2), np.random.default_rng(1))
        paint_left = robot.paint_cells()
    finally:
        sim.close()
    assert report.arm_failures == ["aborted: the arm controller stopped mid-way"]
    assert report.stop_reason.startswith("the table as seen needs no more wiping"), report.stop_reason
    assert report.converged and len(report.rounds) >= 1 and paint_left <= 0.05 * paint_before, paint_left


class _ArmAlwaysFails(SimulatedTable):
    def execute(self, trajectory):
        raise ArmMotionFailed("rejected: the arm controller is in a fault state")


def test_an_arm_that_keeps_failing_ends_the_run_incomplete_with_the_reason():
    scenario = table_scenario("table", seed=1)
    sim = ManipulationSimulation(scenario, ManipulationConfig(camera=CAMERA), seed=1)
    try:
        arm = Pr2RightArm(scenario.pr2.base_xy_yaw, scenario.pr2.torso_m)
        report = clean_table(_ArmAlwaysFails(sim), arm, TableCleaningParameters(classes=2, max_arm_failures=2),
                             np.random.default_rng(1))
    finally:
        sim.close()
    assert not report.completed and report.cleaning_steps == 0
    assert report.stop_reason.startswith("stopped: the arm failed (rejected: the arm controller is in a fault state)")
    assert report.arm_failures == ["rejected: the arm controller is in a fault state"]

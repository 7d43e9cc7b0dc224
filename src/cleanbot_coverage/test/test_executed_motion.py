"""The one judge of an executed joint path: sponge collisions, arm-link collisions and touched patches at the
plan's own steps, and the approach left out of what is judged."""
from pathlib import Path

import numpy as np
import pytest

from cleanbot_coverage.arm_collision import ArmCollision
from cleanbot_coverage.arm_kinematics import Pr2RightArm, surface_tool_pose
from cleanbot_coverage.arm_motion import MotionParameters
from cleanbot_coverage.collision_scene import CollisionScene
from cleanbot_coverage.euclidean_graph import GraphParameters
from cleanbot_coverage.executed_motion import TouchTargets, after_approach, judge_executed_motion, record_gaps
from cleanbot_coverage.sponge_sweep import SpongeSweep
from cleanbot_coverage.touch import densify_joint_path
from cleanbot_models.scenario import ObjectPart, load_scenario

CONFIG = Path(__file__).resolve().parents[3] / "config" / "scenarios"
STROKE_Z = 0.55
UP = np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def stroke():
    """A 10 cm stroke of the sponge face down at z = 0.55 in front of the PR2, as two IK solutions."""
    setup = load_scenario("objects", [CONFIG]).pr2
    arm = Pr2RightArm(setup.base_xy_yaw, setup.torso_m)
    start, end = np.array([0.55, -0.5, STROKE_Z]), np.array([0.65, -0.5, STROKE_Z])
    rng = np.random.default_rng(0)
    q_start = arm.solve(surface_tool_pose(start, UP, end - start), rng=rng)
    q_end = arm.solve(surface_tool_pose(end, UP, end - start), rng=rng, seed=q_start)
    assert q_start is not None and q_end is not None
    return arm, np.vstack([q_start, q_end]), start, end


def _table(top_z: float) -> ObjectPart:
    return ObjectPart("table", "box", (0.6, -0.5, top_z - 0.025), (0.4, 0.4, 0.05))


def test_a_stroke_above_the_table_is_clear_and_one_into_it_collides_at_every_pose(stroke):
    arm, joints, _, _ = stroke
    parameters = MotionParameters()
    above = judge_executed_motion(joints, arm, SpongeSweep(arm, CollisionScene([_table(STROKE_Z - 0.01)]),
                                                           GraphParameters()), None, parameters)
    assert above.colliding_pose_count == 0 and above.sponge_parts == ()
    assert above.checked_pose_count == len(densify_joint_path(joints, arm.limits.continuous, parameters.check_step_rad))
    assert above.sponge_distance_m == pytest.approx(0.10, abs=0.005)
    # Without an arm check the links are not judged, and the line says nothing of them.
    assert above.arm_colliding_pose_count == -1 and "arm" not in above.describe()
    assert above.describe() == f"no collision of the sponge in {above.checked_pose_count} executed poses"
    into = judge_executed_motion(joints, arm, SpongeSweep(arm, CollisionScene([_table(STROKE_Z + 0.01)]),
                                                          GraphParameters()), None, parameters)
    assert into.colliding_pose_count == into.checked_pose_count and into.sponge_parts == ("table",)
    assert into.describe().startswith(f"the sponge collided at {into.checked_pose_count} of ")


def test_the_arm_links_are_judged_at_the_plans_own_arm_step(stroke):
    arm, joints, start, _ = stroke
    block = ObjectPart("block", "box", tuple(start), (2.0, 2.0, 2.0))   # the whole arm inside a solid
    scene = CollisionScene([block])
    sweep, links = SpongeSweep(arm, scene, GraphParameters()), ArmCollision(arm, scene)
    for step in (0.03, 0.005):
        report = judge_executed_motion(joints, arm, sweep, links, MotionParameters(arm_check_step_rad=step))
        assert report.arm_checked_pose_count == len(densify_joint_path(joints, arm.limits.continuous, step))
        assert report.arm_colliding_pose_count == report.arm_checked_pose_count
        assert all(name.endswith("/block") for name in report.arm_parts) and "r_forearm_link/block" in report.arm_parts
    assert "an arm link collided at" in report.describe()
    clear = judge_executed_motion(joints, arm, SpongeSweep(arm, CollisionScene([]), GraphParameters()),
                                  ArmCollision(arm, CollisionScene([])), MotionParameters())
    assert clear.arm_colliding_pose_count == 0
    assert clear.describe().endswith(f"no collision of the arm's links in {clear.arm_checked_pose_count} executed "
                                     "configurations")


def test_touched_patches_are_counted_against_the_planned_ones_and_all_targets(stroke):
    arm, joints, start, end = stroke
    centres = np.array([start, (start + end) / 2, end, start + [0.0, 0.2, 0.0]])
    targets = TouchTargets(centres, np.tile(UP, (4, 1)), np.array([True, False, True, True]))
    report = judge_executed_motion(joints, arm, SpongeSweep(arm, CollisionScene([]), GraphParameters()), None,
                                   MotionParameters(), targets)
    assert report.touch.touched.tolist() == [True, True, True, False]
    assert (report.planned_touched_count, report.planned_count) == (2, 3)
    assert report.describe().startswith("sponge touched 2 of 3 planned patches (66.7%), 3 of 4 reachable (75.0%); ")


def test_the_approach_is_left_out_of_the_judged_motion():
    first = np.full(7, 0.5)
    recorded = np.vstack([np.zeros(7), np.full(7, 0.3), first + 0.01, first + 0.2])
    assert np.array_equal(after_approach(recorded, first), recorded[2:])
    # The continuous joints' wrap counts as arrived: 0.5 + 2 pi is the plan's first configuration.
    wrapped = recorded.copy()
    wrapped[2, 4] += 2 * np.pi
    assert np.array_equal(after_approach(wrapped, first), wrapped[2:])
    assert np.array_equal(after_approach(recorded[:2], first), recorded[:2])   # never arrived: all of it


def test_states_lost_on_the_way_are_named_as_gaps_in_the_record():
    stamps = np.arange(0.0, 10.0, 0.0025)                  # 400 Hz
    assert record_gaps(stamps).count == 0
    lost = np.delete(stamps, np.r_[100:500, 2000:2003])     # 1 s and 10 ms lost
    gaps = record_gaps(lost)
    assert gaps.count == 2 and gaps.longest_s == pytest.approx(1.0025) and gaps.median_s == pytest.approx(0.0025)
    assert gaps.describe().startswith("2 gaps in the joint states (longest 1.00")
    # A jittery stream (a state twice as late as the median now and then) has no gaps; an empty one neither.
    jitter = stamps.copy()
    jitter[1::50] += 0.002
    assert record_gaps(jitter).count == 0 and record_gaps(np.array([])).count == 0

"""The scenario's cleaning set-up (ch. 6, 7): the vacuum robot's dock and the unit's p_clean, with their checks."""
import math

import pytest

from cleanbot_models.scenario import DEFAULT_P_CLEAN, find_scenario
from cleanbot_tools.errors import UserError

ROOM = """
floor: {min: [0, 0], max: [4, 3]}
walls:
  - {from: [0, 0], to: [4, 0]}
  - {from: [2, 0], to: [2, 2]}
boxes:
  - {name: cabinet, center: [3.0, 2.0], size: [1.0, 0.2, 0.8], yaw: 0.7853981634}
robot: {start: [1.0, 1.0, 0.5]}
"""


def _room(tmp_path, extra: str = "", name: str = "room"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(ROOM + extra)
    return find_scenario(str(path))


def _error(tmp_path, extra: str) -> str:
    with pytest.raises(UserError) as error:
        _room(tmp_path, extra)
    message = str(error.value)
    assert "\n" not in message and "room.yaml" in message
    return message


def test_the_apartment_has_its_dock_near_the_start_and_its_p_clean():
    apartment = find_scenario("apartment")
    assert apartment.dock == (0.3, 1.0, 0.0)
    assert math.dist(apartment.dock[:2], apartment.robot_start[:2]) < 1.0
    assert apartment.dirt_p_clean == 0.8
    assert find_scenario("apartment_featurepoor").dock == apartment.dock    # built on the apartment


def test_without_a_dock_the_robot_docks_where_it_starts_and_p_clean_is_the_default(tmp_path):
    room = _room(tmp_path)
    assert room.dock == room.robot_start == (1.0, 1.0, 0.5)
    assert room.dirt_p_clean == DEFAULT_P_CLEAN


def test_a_dock_and_p_clean_given_are_taken(tmp_path):
    room = _room(tmp_path, "dock: [0.5, 2.5, 3.14]\ndirt: {p_clean: 1.0}\n")
    assert room.dock == (0.5, 2.5, 3.14) and room.dirt_p_clean == 1.0
    assert _room(tmp_path, "dirt: {p_clean: 0}\n").dirt_p_clean == 0.0


def test_the_pr2_has_no_dock_and_may_not_be_given_one(tmp_path):
    assert find_scenario("objects").dock is None
    path = tmp_path / "arm.yaml"
    path.write_text("floor: {min: [0, 0], max: [2, 2]}\nrobot: {type: pr2}\ndock: [1, 1, 0]\n")
    with pytest.raises(UserError, match="dock is for the vacuum robot"):
        find_scenario(str(path))


@pytest.mark.parametrize("dock,why", [
    ("[1.0, .nan, 0.0]", "dock must be [x, y, yaw] of finite numbers"),
    ("[1.0, 1.0, .inf]", "dock must be [x, y, yaw] of finite numbers"),
    ("[1.0, 1.0]", "dock must be [x, y, yaw]"),
    ("[a, b, c]", "dock must be [x, y, yaw]"),
    ("[5.0, 1.0, 0.0]", "dock (5, 1) is outside the floor [0, 4] x [0, 3]"),
    ("[1.0, -0.5, 0.0]", "is outside the floor"),
    ("[2.0, 1.0, 0.0]", "dock (2, 1) is inside wall 2 (from (2, 0) to (2, 2))"),   # its centre line
    ("[2.04, 0.5, 0.0]", "is inside wall 2"),                      # within its half thickness
    ("[1.0, 0.0, 0.0]", "is inside wall 1"),
    ("[3.3, 2.3, 0.0]", "is inside box 'cabinet'"),                # along the box's rotated long side
])
def test_a_dock_that_is_not_a_finite_pose_on_free_floor_is_a_one_line_error(tmp_path, dock, why):
    assert why in _error(tmp_path, f"dock: {dock}\n")


def test_a_dock_beside_a_rotated_box_but_outside_it_is_free_floor(tmp_path):
    # (3.3, 1.7) is 0.42 m from the cabinet's centre, across its 0.2 m thin side at 45 degrees: outside it.
    assert _room(tmp_path, "dock: [3.3, 1.7, 0.0]\n").dock == (3.3, 1.7, 0.0)
    assert _room(tmp_path, "dock: [2.1, 1.0, 0.0]\n").dock == (2.1, 1.0, 0.0)   # just off the wall's face


@pytest.mark.parametrize("p_clean", ["1.5", "-0.1", ".nan"])
def test_a_p_clean_outside_0_1_is_a_one_line_error(tmp_path, p_clean):
    assert "dirt p_clean must be a probability in [0, 1]" in _error(tmp_path, f"dirt: {{p_clean: {p_clean}}}\n")

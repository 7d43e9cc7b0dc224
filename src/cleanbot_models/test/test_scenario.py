import pytest

from cleanbot_models.scenario import (
    SCENARIO_OBJECTS,
    find_scenario,
    object_parts,
    scenario_object_names,
    scenario_search_dirs,
    scene_parts,
)
from cleanbot_tools.errors import UserError


def test_find_scenario_finds_every_shipped_scenario_by_name():
    for name in ("apartment", "apartment_featurepoor", "table", "table_cloth", "objects"):
        assert find_scenario(name).name == name


def test_an_extra_folder_comes_before_the_installed_scenarios(tmp_path):
    (tmp_path / "apartment.yaml").write_text("description: mine\nfloor: {min: [0, 0], max: [2, 1]}\n")
    mine = find_scenario("apartment", [tmp_path])
    assert mine.description == "mine" and mine.floor_max == (2.0, 1.0)
    assert scenario_search_dirs([tmp_path])[0] == tmp_path
    assert find_scenario("apartment").floor_max != (2.0, 1.0)


def test_a_scenario_in_an_extra_folder_may_build_on_an_installed_one(tmp_path):
    (tmp_path / "dusty.yaml").write_text("base: apartment\ndescription: dusty apartment\n")
    dusty, apartment = find_scenario("dusty", [tmp_path]), find_scenario("apartment")
    assert dusty.description == "dusty apartment" and dusty.walls == apartment.walls


def test_an_unknown_scenario_names_the_known_ones_and_a_path_works_too(tmp_path):
    with pytest.raises(UserError, match=r"unknown scenario 'moon' \(available: .*objects"):
        find_scenario("moon", ["", tmp_path])
    path = tmp_path / "room.yaml"
    path.write_text("floor: {min: [0, 0], max: [3, 3]}\n")
    assert find_scenario(str(path)).name == "room"


def test_objects_are_named_groups_of_parts_of_the_scene():
    scenario = find_scenario("objects")
    assert scenario_object_names(scenario) == list(SCENARIO_OBJECTS)
    chair = object_parts(scenario, "chair")
    assert [p.name for p in chair] == list(SCENARIO_OBJECTS["chair"])
    assert [p.name for p in object_parts(scenario, "chair_seat")] == ["chair_seat"]
    with pytest.raises(ValueError, match="no object 'sofa'.*chair"):
        object_parts(scenario, "sofa")
    names = {part.name for part in scene_parts(scenario)}
    assert {"floor", "chair_seat", "car_body"} <= names
    assert "floor" not in {part.name for part in scene_parts(scenario, include_floor=False)}
    assert scenario_object_names(find_scenario("apartment")) == []

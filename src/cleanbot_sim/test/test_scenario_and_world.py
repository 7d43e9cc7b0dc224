
import pytest

from cleanbot_models.scenario import find_scenario, load_scenario
from cleanbot_sim.world import ROBOT_RADIUS_M, BulletWorld
from cleanbot_tools.errors import UserError


@pytest.fixture(scope="module")
def apartment():
    return find_scenario("apartment")


def test_unknown_scenario_lists_the_available_ones():
    with pytest.raises(UserError, match=r"unknown scenario 'moon' \(available: .*apartment"):
        find_scenario("moon")


def test_broken_scenario_file_is_a_clear_error(tmp_path):
    (tmp_path / "bad.yaml").write_text("walls: []\n")
    with pytest.raises(UserError, match="bad.yaml.*floor"):
        load_scenario("bad", [tmp_path])


def test_robot_collides_with_walls_and_furniture_but_not_in_free_space(apartment):
    world = BulletWorld(apartment)
    try:
        assert not world.collides(apartment.robot_start)
        assert world.collides((ROBOT_RADIUS_M - 0.02, 3.0, 0.0))         # against the west wall
        assert not world.collides((ROBOT_RADIUS_M + 0.08, 3.0, 0.0))
        assert world.collides((2.0, 3.5, 0.0))                          # on a table leg
        assert not world.collides((5.0, 1.45, 0.0))                     # in the kitchen doorway
    finally:
        world.close()

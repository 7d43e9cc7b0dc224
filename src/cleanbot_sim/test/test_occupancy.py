
from cleanbot_models.scenario import find_scenario
from cleanbot_sim.occupancy import FREE, OCCUPIED, occupancy_grid


def test_apartment_grid_marks_walls_doorways_and_furniture():
    grid, cells = occupancy_grid(find_scenario("apartment"), 0.05)
    assert (grid.width, grid.height) == (160, 120)

    def at(x, y):
        row, col = grid.cell_of(x, y)
        return cells[row, col]

    assert at(0.02, 3.0) == OCCUPIED            # west wall
    assert at(5.0, 2.5) == OCCUPIED             # interior wall
    assert at(5.0, 1.45) == FREE                # kitchen doorway
    assert at(2.0, 3.5) == OCCUPIED             # a table leg
    assert at(2.5, 2.0) == FREE                 # living room floor
    assert at(6.6, 0.35) == OCCUPIED            # kitchen cabinets


def test_featurepoor_variant_keeps_the_geometry_and_changes_the_look():
    rich = find_scenario("apartment")
    poor = find_scenario("apartment_featurepoor")
    assert poor.walls == rich.walls and poor.boxes == rich.boxes
    assert poor.appearance.walls.texture == "sparse" and rich.appearance.walls.texture == "posters"

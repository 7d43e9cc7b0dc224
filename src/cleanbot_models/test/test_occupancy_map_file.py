"""Occupancy grids on disk (map_server format): what map_builder writes reads back cell for cell, a scenario's
recorded map is found beside the scenario that names it, and files we cannot read say why."""
import numpy as np
import pytest

from cleanbot_models.occupancy_map_file import FREE, OCCUPIED, UNKNOWN, read_occupancy_grid, write_occupancy_grid
from cleanbot_models.scenario import find_scenario
from cleanbot_tools.errors import UserError


def _grid() -> np.ndarray:
    grid = np.full((4, 6), FREE, np.int8)
    grid[0, :] = OCCUPIED            # the bottom row (min y) is a wall
    grid[3, 4:] = UNKNOWN            # the top right is unseen
    return grid


def test_a_written_grid_reads_back_with_its_unknown_cells_and_origin(tmp_path):
    write_occupancy_grid(_grid(), (1.5, -2.0), 0.05, tmp_path / "room.yaml")
    geometry, cells = read_occupancy_grid(tmp_path / "room.yaml")
    np.testing.assert_array_equal(cells, _grid())         # row 0 is min y, as written
    assert (geometry.width, geometry.height, geometry.resolution_m) == (6, 4, 0.05)
    assert (geometry.origin_x_m, geometry.origin_y_m) == (1.5, -2.0)


def test_a_pgm_with_a_comment_and_a_negated_map_read_alike(tmp_path):
    image = np.array([[0, 254], [205, 254]], np.uint8)       # top row first: occupied, free / unknown, free
    (tmp_path / "m.pgm").write_bytes(b"P5\n# made by hand\n2 2\n255\n" + image.tobytes())
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    _, cells = read_occupancy_grid(tmp_path / "m.yaml")
    np.testing.assert_array_equal(cells, [[UNKNOWN, FREE], [OCCUPIED, FREE]])
    (tmp_path / "n.pgm").write_bytes(b"P5\n2 2\n255\n" + (255 - image).tobytes())
    (tmp_path / "n.yaml").write_text("image: n.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    np.testing.assert_array_equal(read_occupancy_grid(tmp_path / "n.yaml")[1], cells)


@pytest.mark.parametrize("yaml_text, image, message", [
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     b"P5\n1 1\n255\n\xfe", "rotated map is not supported"),
    ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     b"P2\n1 1\n255\n254\n", "only binary 8-bit PGM"),
    ("image: other.pgm\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
     b"P5\n1 1\n255\n\xfe", "does not exist"),
    ("image: m.pgm\norigin: [0, 0, 0]\n", b"P5\n1 1\n255\n\xfe", "not a map_server map"),
])
def test_a_map_file_we_cannot_read_says_why(tmp_path, yaml_text, image, message):
    (tmp_path / "m.pgm").write_bytes(image)
    (tmp_path / "m.yaml").write_text(yaml_text)
    with pytest.raises(UserError, match=message):
        read_occupancy_grid(tmp_path / "m.yaml")


def test_a_scenario_finds_its_recorded_map_beside_itself_also_through_a_base(tmp_path):
    (tmp_path / "maps").mkdir()
    write_occupancy_grid(_grid(), (0.0, 0.0), 0.05, tmp_path / "maps" / "room.yaml")
    (tmp_path / "recorded.yaml").write_text("base: open_rectangle\nrobot_map: maps/room.yaml\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "again.yaml").write_text(f"base: recorded\ndescription: on {tmp_path}\n")
    for name in ("recorded", "again"):
        scenario = find_scenario(name, [tmp_path, tmp_path / "sub"])
        assert scenario.robot_map == (tmp_path / "maps" / "room.yaml").resolve()
    assert find_scenario("open_rectangle").robot_map is None
    (tmp_path / "broken.yaml").write_text("base: open_rectangle\nrobot_map: maps/none.yaml\n")
    with pytest.raises(UserError, match="robot_map must name a map_server YAML file that exists"):
        find_scenario("broken", [tmp_path])

"""The table's noise (thesis Fig. 5.5b): a sponge that smears the paint it removes, and camera noise on the images."""
from dataclasses import replace

import numpy as np
import pytest

from cleanbot_models.scenario import find_scenario, load_scenario
from cleanbot_sim.manipulation import ManipulationSimulation
from cleanbot_sim.table_surface import PAINT, TableSurface
from cleanbot_tools.errors import UserError

NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1))


def _surface(smear_probability: float, seed: int = 0) -> TableSurface:
    """The plain table's surface, all cloth, wiping always removing paint."""
    setup = replace(find_scenario("table").table, p_remove_paint=1.0, smear_probability=smear_probability)
    surface = TableSurface(setup, np.random.default_rng(seed))
    surface.classes[:] = surface.cloth
    return surface


def _wipe_one(surface: TableSurface, r: int, c: int) -> int:
    surface.classes[r, c] = PAINT
    mask = np.zeros_like(surface.classes, dtype=bool)
    mask[r, c] = True
    return surface.wipe(mask)


def test_a_certain_smear_moves_the_wiped_paint_onto_exactly_one_cloth_neighbour():
    surface = _surface(1.0)
    r, c = surface.rows // 2, surface.cols // 2
    version = surface.version
    assert _wipe_one(surface, r, c) == 2      # the removal and the smear
    assert surface.classes[r, c] == surface.cloth[r, c]
    smeared = np.argwhere(surface.classes == PAINT)
    assert len(smeared) == 1 and tuple(smeared[0] - (r, c)) in NEIGHBOURS
    assert surface.version == version + 1


def test_a_smear_lands_only_on_cloth_neighbours_inside_the_table():
    surface = _surface(1.0)
    # A corner cell with its one inside neighbour along x already paint: the smear can only go along y.
    surface.classes[0, 1] = PAINT
    assert _wipe_one(surface, 0, 0) == 2
    assert surface.classes[1, 0] == PAINT and surface.classes[0, 0] != PAINT
    assert (surface.classes == PAINT).sum() == 2
    # Every neighbour paint: nothing to smear onto, only the removal.
    surface.classes[:] = PAINT
    assert _wipe_one(surface, 3, 3) == 1
    assert (surface.classes != PAINT).sum() == 1


def test_without_smear_a_wipe_only_removes_paint_and_draws_as_before():
    surface = _surface(0.0, seed=4)
    reference = np.random.default_rng(4)
    r, c = surface.rows // 2, surface.cols // 2
    assert _wipe_one(surface, r, c) == 1
    assert (surface.classes == PAINT).sum() == 0
    # One draw per cell of the mask and nothing more: a seed's wipes are those of the table without smearing.
    reference.random(surface.classes.shape)
    assert surface.rng.random() == reference.random()


def test_half_the_wipes_smear_at_probability_one_half_onto_each_neighbour_alike():
    surface = _surface(0.5, seed=1)
    r, c = surface.rows // 2, surface.cols // 2
    smears, where = 0, {}
    for _ in range(800):
        surface.classes[:] = surface.cloth
        if _wipe_one(surface, r, c) == 2:
            smears += 1
            offset = tuple(np.argwhere(surface.classes == PAINT)[0] - (r, c))
            where[offset] = where.get(offset, 0) + 1
    assert 0.44 < smears / 800 < 0.56
    assert set(where) == set(NEIGHBOURS) and min(where.values()) > smears / 4 * 0.7


@pytest.mark.parametrize("key, value", [("smear_probability", 1.5), ("smear_probability", -0.1),
                                        ("smear_probability", ".nan"), ("image_noise_std", -1.0),
                                        ("image_noise_std", ".inf")])
def test_a_scenario_with_an_invalid_table_noise_is_refused_naming_the_field(tmp_path, key, value):
    (tmp_path / "noisy.yaml").write_text(f"floor: {{min: [0, 0], max: [1, 1]}}\ntable: {{{key}: {value}}}\n")
    with pytest.raises(UserError, match=f"noisy.yaml.*table {key} must be"):
        load_scenario("noisy", [tmp_path])


def test_the_table_noise_is_read_from_the_scenario_and_is_off_by_default(tmp_path):
    (tmp_path / "noisy.yaml").write_text(
        "floor: {min: [0, 0], max: [1, 1]}\ntable: {smear_probability: 0.2, image_noise_std: 6}\n"
    )
    table = load_scenario("noisy", [tmp_path]).table
    assert (table.smear_probability, table.image_noise_std) == (0.2, 6.0)
    for name in ("table", "table_cloth"):
        table = find_scenario(name).table
        assert (table.smear_probability, table.image_noise_std) == (0.0, 0.0), name


def _render(image_noise_std: float, seed: int):
    base = find_scenario("table")
    sim = ManipulationSimulation(replace(base, table=replace(base.table, image_noise_std=image_noise_std)), seed=seed)
    try:
        state = sim.rng.bit_generator.state
        rgb, depth = sim.render()
        return rgb, depth, sim.rng.bit_generator.state != state
    finally:
        sim.close()


def test_image_noise_changes_each_channel_by_about_its_std_and_repeats_with_the_seed():
    std = 8.0
    clean, clean_depth, clean_drew = _render(0.0, seed=3)
    again, _, _ = _render(0.0, seed=5)
    noisy, noisy_depth, noisy_drew = _render(std, seed=3)
    repeated, _, _ = _render(std, seed=3)
    other, _, _ = _render(std, seed=4)
    assert np.array_equal(clean, again) and not clean_drew      # no noise: the clean image, no draw
    assert noisy.dtype == np.uint8 and noisy.shape == clean.shape and noisy_drew
    # E|N(0, std)| = std sqrt(2 / pi), about 0.8 std; clipping at 0 and 255 takes a little off.
    mean_change = np.abs(noisy.astype(float) - clean).mean()
    assert 0.5 * std * 0.8 < mean_change < 1.2 * std * 0.8, mean_change
    assert np.array_equal(noisy, repeated) and not np.array_equal(noisy, other)
    assert np.array_equal(noisy_depth, clean_depth, equal_nan=True)

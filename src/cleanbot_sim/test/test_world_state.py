import numpy as np
import pytest

from cleanbot_models.scenario import find_scenario
from cleanbot_sim.vacuum import VacuumSimulation
from cleanbot_sim.world_state import resume_world_state, save_world_state


def _drive(sim: VacuumSimulation, seconds: float) -> list[int]:
    sim.set_command(0.3, 0.2)
    counts = []
    for step in range(int(seconds * sim.config.rate_hz)):
        sim.set_command(0.3, 0.2)
        sim.step()
        if step % 5 == 4:
            counts.append(sim.read_dirt_sensor())
    return counts


def test_a_resumed_world_goes_on_where_the_saved_one_ended(tmp_path):
    sim = VacuumSimulation(find_scenario("apartment"), seed=4)
    _drive(sim, 2.0)
    save_world_state(sim, tmp_path / "world.npz")
    left, cleaned = sim.dirt.dirt.copy(), sim.dirt.last_cleaned_s.copy()

    later = VacuumSimulation(find_scenario("apartment"), seed=99)   # the saved generator wins over the seed
    message = resume_world_state(later, tmp_path / "world.npz", after_s=3600.0)
    assert later.time_s == pytest.approx(sim.time_s + 3600.0) and "3600 s later" in message
    assert np.array_equal(later.dirt.last_cleaned_s, cleaned, equal_nan=True)
    arrived = later.dirt.dirt - left
    assert (arrived >= 0).all()
    # Eq. 6.1 over the hour between the runs: the expected arrivals are rate * 3600 per cell.
    assert arrived.sum() == pytest.approx((later.dirt.rate_per_s * 3600.0).sum(), rel=0.05)
    assert later.pose == tuple(later.scenario.robot_start) and later.odom_pose == (0.0, 0.0, 0.0)


def test_a_chain_of_runs_from_one_seed_is_the_same_each_time(tmp_path):
    def chain(folder):
        folder.mkdir()
        counts = []
        for _run in range(2):
            sim = VacuumSimulation(find_scenario("apartment"), seed=5)
            if (folder / "world.npz").exists():
                resume_world_state(sim, folder / "world.npz", after_s=600.0)
            counts.append(_drive(sim, 1.0))
            save_world_state(sim, folder / "world.npz")
            sim.close()
        return counts, np.load(folder / "world.npz")["dirt"]

    (counts_a, dirt_a), (counts_b, dirt_b) = chain(tmp_path / "a"), chain(tmp_path / "b")
    assert counts_a == counts_b and np.array_equal(dirt_a, dirt_b)


@pytest.mark.parametrize("scenario", ["apartment_featurepoor"])
def test_a_world_of_another_scenario_or_a_broken_file_is_a_clear_error(tmp_path, scenario):
    save_world_state(VacuumSimulation(find_scenario("apartment")), tmp_path / "world.npz")
    with pytest.raises(ValueError, match="is of scenario 'apartment'"):
        resume_world_state(VacuumSimulation(find_scenario(scenario)), tmp_path / "world.npz", 0.0)
    (tmp_path / "broken.npz").write_bytes(b"no world")
    with pytest.raises(ValueError, match="cannot be read"):
        resume_world_state(VacuumSimulation(find_scenario("apartment")), tmp_path / "broken.npz", 0.0)
    with pytest.raises(ValueError, match="non-negative"):
        resume_world_state(VacuumSimulation(find_scenario("apartment")), tmp_path / "world.npz", float("nan"))

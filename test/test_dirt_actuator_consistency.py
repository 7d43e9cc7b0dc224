"""The simulator's ground truth and the ch. 7 joint filter remove dirt by one actuator model: a pass over a cell
is the same pass in both (cleanbot_models.dirt_actuator, cleaning_unit.cells_under_unit)."""
import numpy as np

from cleanbot_dirt.joint_filter import DirtModel, JointFilter
from cleanbot_dirt.particle_filter import ParticleSet
from cleanbot_models.cleaning_unit import CleaningUnit
from cleanbot_models.grid import GridGeometry
from cleanbot_models.odometry_motion_model import OdometryMotionModel
from cleanbot_sim.dirt_world import DirtWorld

UNIT = CleaningUnit(width_m=0.30, depth_m=0.05)


def test_a_turn_on_the_spot_beside_a_cell_is_one_pass_in_the_simulator_and_the_joint_filter():
    """The robot turns a full circle in 100 steps with its centre 1.5 cm below a cell of 1000 specks: the unit is
    over the cell throughout, one pass, so the cell loses Binom(1000, p_clean) (800 +- 13), in the simulator's ground
    truth and in the joint filter's particles alike (the filter's 'held' is the same exact overlap). With the pass
    ended by area samples, the unit left the cell between sweeps and it lost 924-944 (seeds 0-2)."""
    grid = GridGeometry(0.1, 3, 3)
    headings = np.linspace(0.0, 2 * np.pi, 101)
    poses = [(0.15, 0.085, yaw) for yaw in headings]
    world = DirtWorld(grid, np.zeros(grid.shape), 0.8, np.random.default_rng(1))
    world.dirt[1, 1] = 1000
    for a, b in zip(poses[:-1], poses[1:]):
        world.clean([a, b], UNIT)
    assert 1000 - world.dirt[1, 1] < 800 + 4 * 13
    prior = np.zeros(grid.shape)
    prior[1, 1] = 1000.0
    particles = ParticleSet.gaussian(poses[0], np.diag([1e-12] * 3), 20, np.random.default_rng(2))
    joint = JointFilter(particles, grid, prior, DirtModel(0.8, unit=UNIT), np.random.default_rng(3))
    for a, b in zip(poses[:-1], poses[1:]):
        joint.move(a, b, OdometryMotionModel.with_alphas(0.0, 0.0, 0.0, 0.0))
    assert 1000 - joint.belief()[1, 1] < 800 + 4 * 13 / np.sqrt(20)

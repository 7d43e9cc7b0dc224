"""False loop closures injected into the real pose graph of the 100 TUM frames: a robust kernel keeps the ATE
within 10 % of the clean graph's; without one the trajectory degrades."""
import copy

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cleanbot_slam.evaluation import absolute_trajectory_error
from cleanbot_slam.frontend import FrontendConfig, PinholeIntrinsics
from cleanbot_slam.offline import build_pose_graph
from cleanbot_slam.pose_graph import KIND_VISUAL, Edge
from cleanbot_tools.tum import read_tum_trajectory

FR1 = PinholeIntrinsics(517.306408, 516.469215, 318.643040, 255.313989)


@pytest.fixture(scope="module")
def real_graph(shared_data_dir):
    folder = shared_data_dir / "tum" / "rgbd_dataset_freiburg1_xyz_first100"
    return build_pose_graph(folder, FR1, FrontendConfig()).graph, read_tum_trajectory(folder / "groundtruth.txt")


def _ate(graph, ground_truth, kernel, parameter):
    result = graph.optimise(kernel, parameter)
    vertices = sorted(result.poses)
    return absolute_trajectory_error(*ground_truth, [graph.stamps[v] for v in vertices],
                                     [result.poses[v] for v in vertices]).rmse_m


def _with_false_loop_closures(graph, count, rng):
    corrupted = copy.deepcopy(graph)
    typical = np.median([e.information for e in graph.edges if e.kind == KIND_VISUAL], axis=0)
    vertices = sorted(graph.initial)
    for _ in range(count):
        a, b = sorted(rng.choice(vertices, 2, replace=False))
        wrong = np.eye(4)
        wrong[:3, :3] = Rotation.from_rotvec(rng.normal(0, 0.3, 3)).as_matrix()
        wrong[:3, 3] = rng.normal(0, 0.3, 3)
        corrupted.add_edge(Edge(int(a), int(b), wrong, typical, KIND_VISUAL, 200))
    return corrupted


@pytest.fixture(scope="module")
def corrupted_graph(real_graph):
    """The real graph with 20 false loop closures, the same (one seed) for every kernel: built once."""
    return _with_false_loop_closures(real_graph[0], 20, np.random.default_rng(5))


@pytest.fixture(scope="module")
def ates_without_kernel(real_graph, corrupted_graph):
    """(clean, corrupted) ATE without a robust kernel: it does not depend on the kernel under test, so both graphs
    are optimised without one once for all the kernels."""
    graph, ground_truth = real_graph
    return _ate(graph, ground_truth, "none", 1.0), _ate(corrupted_graph, ground_truth, "none", 1.0)


@pytest.mark.parametrize("kernel,parameter", [("huber", 1.0), ("dcs", 10.0)])
def test_robust_kernel_keeps_the_ate_with_false_loop_closures(real_graph, corrupted_graph, ates_without_kernel,
                                                              kernel, parameter):
    graph, ground_truth = real_graph
    clean = _ate(graph, ground_truth, kernel, parameter)
    assert _ate(corrupted_graph, ground_truth, kernel, parameter) < 1.10 * clean
    clean_without_kernel, corrupted_without_kernel = ates_without_kernel
    assert corrupted_without_kernel > 2.0 * clean_without_kernel

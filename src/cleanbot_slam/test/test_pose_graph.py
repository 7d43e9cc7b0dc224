import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cleanbot_slam.pose_graph import Edge, PoseGraph, information_to_gtsam


def _pose(x, y, z, rx, ry, rz):
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_rotvec([rx, ry, rz]).as_matrix()
    matrix[:3, 3] = (x, y, z)
    return matrix


def _square_loop(rng, noise_m):
    """Eight poses around a square, a chain of noisy odometry edges and one exact loop closure."""
    truth = [_pose(np.cos(a) * 2, np.sin(a) * 2, 0.1 * k, 0, 0, a + np.pi / 2)
             for k, a in enumerate(np.linspace(0, 2 * np.pi, 8, endpoint=False))]
    graph = PoseGraph()
    estimate = truth[0]
    information = np.diag([1 / noise_m**2] * 3 + [1 / 0.01**2] * 3)
    for k in range(8):
        if k:
            relative = np.linalg.inv(truth[k - 1]) @ truth[k]
            noisy = relative @ _pose(*rng.normal(0, noise_m, 3), *rng.normal(0, 0.01, 3))
            estimate = estimate @ noisy
            graph.add_vertex(k, float(k), estimate)
            graph.add_edge(Edge(k - 1, k, noisy, information))
        else:
            graph.add_vertex(0, 0.0, truth[0])
    graph.add_edge(Edge(7, 0, np.linalg.inv(truth[7]) @ truth[0], information * 100))
    return truth, graph


def _position_error(truth, poses):
    return np.sqrt(np.mean([np.sum((truth[k][:3, 3] - poses[k][:3, 3]) ** 2) for k in range(len(truth))]))


# DCS with a small phi takes a loop closure against a drifted chain for an outlier (dependencies.md): a large
# phi keeps it, as the backend's default does.
@pytest.mark.parametrize("kernel,parameter", [("none", 1.0), ("huber", 10.0), ("dcs", 1000.0)])
def test_loop_closure_reduces_the_drift_of_the_chain(kernel, parameter):
    truth, graph = _square_loop(np.random.default_rng(4), noise_m=0.05)
    before = _position_error(truth, graph.initial)
    result = graph.optimise(kernel, kernel_parameter=parameter)
    assert result.final_error < result.initial_error
    assert _position_error(truth, result.poses) < 0.6 * before
    assert np.allclose(result.poses[0], truth[0])   # the first pose is the fixed gauge


def test_information_is_reordered_to_gtsam_rotation_first():
    information = np.diag([1.0, 2.0, 3.0, 10.0, 20.0, 30.0])   # x y z roll pitch yaw
    assert np.diag(information_to_gtsam(information)).tolist() == [10.0, 20.0, 30.0, 1.0, 2.0, 3.0]


def test_edges_to_unknown_vertices_and_bad_information_are_rejected():
    graph = PoseGraph()
    graph.add_vertex(0, 0.0, np.eye(4))
    with pytest.raises(ValueError, match="vertex 1 is not in the graph"):
        graph.add_edge(Edge(0, 1, np.eye(4), np.eye(6)))
    graph.add_vertex(1, 1.0, np.eye(4))
    with pytest.raises(ValueError, match="positive definite"):
        graph.add_edge(Edge(0, 1, np.eye(4), -np.eye(6)))
    with pytest.raises(ValueError, match="finite 4x4"):
        graph.add_vertex(2, 2.0, np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="robust kernel"):
        graph.optimise("cauchy")


def test_incremental_mode_reaches_the_batch_solution_frame_by_frame():
    from cleanbot_slam.pose_graph import IncrementalPoseGraph
    truth, graph = _square_loop(np.random.default_rng(3), 0.05)
    batch = graph.optimise().poses
    online = IncrementalPoseGraph()
    by_target = {}
    for edge in graph.edges:
        by_target.setdefault(max(edge.from_id, edge.to_id), []).append(edge)
    for vertex in sorted(graph.initial):
        online.update({vertex: (graph.stamps[vertex], graph.initial[vertex])}, by_target.get(vertex, []))
    poses = online.poses()
    assert online.edge_count == len(graph.edges)
    # Within a millimetre of batch LM, and closer to the truth than the drifted chain.
    assert max(np.linalg.norm(poses[k][:3, 3] - batch[k][:3, 3]) for k in batch) < 1e-3
    assert _position_error(truth, poses) < _position_error(truth, graph.initial)


def test_incremental_mode_rejects_unknown_vertices_and_duplicates():
    from cleanbot_slam.pose_graph import IncrementalPoseGraph
    online = IncrementalPoseGraph()
    online.update({0: (0.0, np.eye(4))}, [])
    with pytest.raises(ValueError, match="already in the graph"):
        online.update({0: (0.0, np.eye(4))}, [])
    with pytest.raises(ValueError, match="vertex 5 is not in the graph"):
        online.update({1: (1.0, np.eye(4))}, [Edge(5, 1, np.eye(4), np.eye(6))])
    with pytest.raises(ValueError, match="robust kernel"):
        IncrementalPoseGraph("cauchy")

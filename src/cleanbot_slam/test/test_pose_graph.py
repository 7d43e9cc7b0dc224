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


def _random_loop_graph(n: int, rng) -> PoseGraph:
    """n poses on a helix, each tied to its 8 predecessors and to up to 3 random earlier poses, as the frontend's
    random loop-closure candidates tie a sequence that stays in one place (fr1/xyz). benchmarks/slam_scaling.py
    --gauges builds the same graphs."""
    truth = [_pose(np.cos(a) * 3, np.sin(a) * 3, 0.01 * k, 0, 0, a + np.pi / 2)
             for k, a in enumerate(np.linspace(0, 4 * np.pi, n))]
    information = np.diag([1 / 0.01**2] * 3 + [1 / 0.005**2] * 3)

    def noisy(j, k):
        return np.linalg.inv(truth[j]) @ truth[k] @ _pose(*rng.normal(0, 0.01, 3), *rng.normal(0, 0.005, 3))

    graph = PoseGraph()
    graph.add_vertex(0, 0.0, truth[0])
    estimate = truth[0]
    for k in range(1, n):
        estimate = estimate @ noisy(k - 1, k)
        graph.add_vertex(k, float(k), estimate)
        for j in range(max(0, k - 8), k):
            graph.add_edge(Edge(j, k, noisy(j, k), information))
        for j in (int(j) for j in rng.choice(k, size=min(k, 3), replace=False)):
            if j < k - 8:
                graph.add_edge(Edge(j, k, noisy(j, k), information))
    return graph


def test_a_250_pose_graph_with_random_loop_closures_optimises_in_seconds():
    """Issue 13 item 6: with gtsam's hard constraint as the gauge this graph took 84 s (one elimination, QR on the
    root clique, 19 s), with the tight isotropic prior 1.3 s, to the same poses; the bound leaves room for a
    loaded machine."""
    graph = _random_loop_graph(250, np.random.default_rng(0))
    result = graph.optimise("huber", 1.0)
    assert result.final_error < 0.3 * result.initial_error
    assert result.seconds < 20.0, result.seconds


def test_the_isotropic_gauge_gives_the_poses_of_a_hard_constraint():
    import gtsam

    from cleanbot_slam.pose_graph import between_factor
    _, graph = _square_loop(np.random.default_rng(5), noise_m=0.05)
    factors, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    for vertex, pose in graph.initial.items():
        values.insert(vertex, gtsam.Pose3(pose))
    factors.add(gtsam.PriorFactorPose3(0, gtsam.Pose3(graph.initial[0]), gtsam.noiseModel.Constrained.All(6)))
    for edge in graph.edges:
        factors.add(between_factor(edge, "none", 1.0))
    hard = gtsam.LevenbergMarquardtOptimizer(factors, values, gtsam.LevenbergMarquardtParams()).optimize()
    poses = graph.optimise().poses
    assert max(np.abs(poses[v] - hard.atPose3(v).matrix()).max() for v in poses) < 1e-6


def test_a_duplicate_vertex_and_a_self_loop_are_rejected_and_change_nothing():
    graph = PoseGraph()
    graph.add_vertex(0, 0.0, np.eye(4))
    graph.add_vertex(1, 1.0, _pose(1, 0, 0, 0, 0, 0))
    with pytest.raises(ValueError, match="vertex 1 is already in the graph"):
        graph.add_vertex(1, 2.0, _pose(5, 0, 0, 0, 0, 0))
    with pytest.raises(ValueError, match="edge 1->1 is a self-loop"):
        graph.add_edge(Edge(1, 1, _pose(0.25, 0, 0, 0, 0, 0), np.eye(6)))
    assert graph.stamps[1] == 1.0 and graph.initial[1][0, 3] == 1.0 and graph.edges == []


@pytest.mark.parametrize("information, expected", [
    (np.eye(6) * 1e300, "outside 1e-09..1e\\+12"),
    (np.eye(6) * 1e-300, "outside 1e-09..1e\\+12"),
    (np.full((6, 6), np.nan), "finite and positive definite"),
    (np.diag([1.0, 1, 1, 1, 1, -1]), "positive definite"),
    (np.triu(np.ones((6, 6))) + np.eye(6), "not symmetric"),
])
def test_information_out_of_range_is_rejected(information, expected):
    graph = PoseGraph()
    graph.add_vertex(0, 0.0, np.eye(4))
    graph.add_vertex(1, 1.0, np.eye(4))
    with pytest.raises(ValueError, match=expected):
        graph.add_edge(Edge(0, 1, np.eye(4), information))


def test_poses_that_are_no_rigid_transform_or_out_of_range_are_rejected():
    graph = PoseGraph()
    sheared = np.eye(4)
    sheared[0, 1] = 0.5
    far = _pose(1e300, 0, 0, 0, 0, 0)
    for pose, expected in ((sheared, "not a rigid transform"), (far, "beyond 1e\\+06 m")):
        with pytest.raises(ValueError, match=expected):
            graph.add_vertex(0, 0.0, pose)
    assert graph.initial == {}


def test_disconnected_parts_are_each_held_at_their_first_vertex():
    graph = PoseGraph()
    information = np.eye(6) * 1e4
    for base, offset in ((0, 0.0), (10, 5.0)):   # two runs: 0-1-2 and 10-11
        graph.add_vertex(base, 0.0, _pose(offset, 0, 0, 0, 0, 0))
    graph.add_vertex(1, 1.0, _pose(0.9, 0, 0, 0, 0, 0))
    graph.add_vertex(2, 2.0, _pose(1.8, 0, 0, 0, 0, 0))
    graph.add_vertex(11, 1.0, _pose(5.5, 0, 0, 0, 0, 0))
    for a, b in ((0, 1), (1, 2), (10, 11)):
        graph.add_edge(Edge(a, b, _pose(1, 0, 0, 0, 0, 0), information))
    poses = graph.optimise().poses
    assert [round(poses[v][0, 3], 6) for v in (0, 1, 2, 10, 11)] == [0.0, 1.0, 2.0, 5.0, 6.0]


def test_incremental_mode_rebuilds_itself_when_gtsam_fails_on_an_update():
    from cleanbot_slam.pose_graph import IncrementalPoseGraph
    truth, graph = _square_loop(np.random.default_rng(3), 0.05)
    online = IncrementalPoseGraph()
    by_target = {}
    for edge in graph.edges:
        by_target.setdefault(max(edge.from_id, edge.to_id), []).append(edge)
    for vertex in range(5):
        online.update({vertex: (graph.stamps[vertex], graph.initial[vertex])}, by_target.get(vertex, []))
    before = online.poses()

    class Failing:
        def update(self, *args):
            raise RuntimeError("Indeterminant linear system detected while working near variable 5")

    online._isam = Failing()
    with pytest.raises(ValueError, match="gtsam could not take the update: Indeterminant"):
        online.update({5: (graph.stamps[5], graph.initial[5])}, by_target[5])
    assert online.rebuilds == 1 and 5 not in online.stamps
    assert all(np.allclose(online.poses()[v], before[v], atol=1e-9) for v in before)
    for vertex in range(5, 8):   # the next good updates go through the rebuilt iSAM2
        online.update({vertex: (graph.stamps[vertex], graph.initial[vertex])}, by_target.get(vertex, []))
    batch = graph.optimise().poses
    assert max(np.linalg.norm(online.poses()[k][:3, 3] - batch[k][:3, 3]) for k in batch) < 1e-3

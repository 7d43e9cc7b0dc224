"""graph_backend in-process (isolated context): updates in, optimised trajectory and TUM file out."""
import numpy as np
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from cleanbot_msgs.msg import PoseGraphEdge, PoseGraphNode, PoseGraphUpdate
from cleanbot_msgs.srv import SaveTrajectory
from cleanbot_slam.nodes.graph_backend import GraphBackendNode
from cleanbot_slam.nodes.qos import POSE_GRAPH_QOS
from cleanbot_tools.testing import wait_for
from cleanbot_tools.tum import read_tum_trajectory


def _call(node, client, request):
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(request)
    wait_for(future.done, 10, f"{client.srv_name} to answer")
    return future.result()


def _update(k: int, x: float, edge_x: float | None) -> PoseGraphUpdate:
    update = PoseGraphUpdate()
    vertex = PoseGraphNode(id=k)
    vertex.stamp.sec = 100 + k
    vertex.pose.position.x = x
    vertex.pose.orientation.w = 1.0
    update.nodes.append(vertex)
    if edge_x is not None:
        edge = PoseGraphEdge(from_id=k - 1, to_id=k, kind=PoseGraphEdge.KIND_VISUAL, inlier_count=50)
        edge.relative_pose.position.x = edge_x
        edge.relative_pose.orientation.w = 1.0
        edge.information = np.eye(6).ravel() * 1e4
        update.edges.append(edge)
    return update


def test_backend_optimises_updates_and_saves_a_tum_trajectory(ros_context, tmp_path):
    backend = ros_context.add(GraphBackendNode(context=ros_context.context))
    probe = ros_context.node("probe")
    paths = []
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    probe.create_subscription(Path, "trajectory", paths.append, latched)
    publisher = probe.create_publisher(PoseGraphUpdate, "pose_graph/updates", POSE_GRAPH_QOS)
    wait_for(lambda: publisher.get_subscription_count() > 0, 5, "the backend's subscription")
    # Initial guesses drift (x = 0, 0.9, 1.8); the edges say each step is exactly 1.0 m.
    for k in range(3):
        publisher.publish(_update(k, 0.9 * k, 1.0 if k else None))
    wait_for(lambda: len(backend._graph.edges) == 2, 5, "both edges to arrive")

    assert _call(probe, probe.create_client(Trigger, "graph_backend/optimize"), Trigger.Request()).success
    wait_for(lambda: paths, 5, "the optimised trajectory")
    assert [round(p.pose.position.x, 6) for p in paths[-1].poses] == [0.0, 1.0, 2.0]

    target = tmp_path / "trajectory.txt"
    response = _call(probe, probe.create_client(SaveTrajectory, "graph_backend/save_trajectory"),
                     SaveTrajectory.Request(path=str(target)))
    assert response.success and response.pose_count == 3
    stamps, poses = read_tum_trajectory(target)
    assert stamps.tolist() == [100.0, 101.0, 102.0]
    assert np.allclose(poses[:, 0, 3], [0.0, 1.0, 2.0], atol=1e-6)


def test_backend_rejects_an_edge_to_an_unknown_vertex_and_keeps_running(ros_context):
    backend = ros_context.add(GraphBackendNode(context=ros_context.context))
    probe = ros_context.node("probe")
    publisher = probe.create_publisher(PoseGraphUpdate, "pose_graph/updates", POSE_GRAPH_QOS)
    wait_for(lambda: publisher.get_subscription_count() > 0, 5, "the backend's subscription")
    publisher.publish(_update(5, 0.0, 1.0))  # edge 4 -> 5, vertex 4 never sent
    publisher.publish(_update(6, 1.0, None))
    # The backend keys vertices itself (0, 1, ... in arrival order): frontend vertex 6 is graph vertex 0.
    wait_for(lambda: backend._store.frontend_id.get(0) == 6, 5, "the next update to be processed")
    assert list(backend._graph.initial) == [0] and backend._graph.edges == []

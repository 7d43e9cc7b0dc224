"""QoS of pose_graph/updates: reliable with a deep transient-local history, so a backend that starts (or
matches) after the frontend still receives every vertex and edge from the first frame on (a fresh-clone CI run
lost the first frame's update to the discovery race otherwise)."""
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

POSE_GRAPH_QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)

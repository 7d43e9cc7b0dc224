"""The QoS profiles cleanbot's nodes share, so that publishers and subscribers of one topic always match.

LATCHED: the last message of a topic for every subscriber that comes later (maps, trajectories, /tf_static);
reliable and transient-local, as map_server and robot_state_publisher use it.
TF_STATIC_SUBSCRIPTION: /tf_static as tf2 listens to it, deep enough for every static frame of a robot.
SENSOR_DATA_SUBSCRIPTION: images, camera_info and scans. Best effort, as rclpy's qos_profile_sensor_data: a
best-effort subscription matches both a best-effort publisher (the simulator, camera drivers) and a reliable
one (bag_player), where a reliable subscription gets nothing from a best-effort publisher (issue 13). Deeper
than qos_profile_sensor_data's 5 so that a consumer busy for a moment loses no frame of a lock-step replay
(bag_player sends the next frame once the frontend has answered, but the map builder is not in that loop).
sensor_subscription(reliability): the same profile, reliable where a node is asked to lose no frame of a
reliable publisher: best effort drops a sample whose fragments do not all arrive in time, or that comes while the
reader's queue is full; a reliable subscription gets them all, but nothing from a best-effort publisher such as
the simulator's camera.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
# The simulator's ground-truth pose: reliable, and the last GROUND_TRUTH_HISTORY poses kept for an evaluation
# subscriber that asks for them (transient local): discovery of a probe started before the simulator has taken
# up to 2.3 s on this machine, and the poses of those seconds were lost to it. Subscribers that do not ask
# (volatile) get the new poses only, as before.
GROUND_TRUTH_HISTORY = 5000
GROUND_TRUTH_POSE = QoSProfile(depth=GROUND_TRUTH_HISTORY, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                               reliability=ReliabilityPolicy.RELIABLE)
TF_STATIC_SUBSCRIPTION = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                    reliability=ReliabilityPolicy.RELIABLE)
SENSOR_RELIABILITIES = {"best_effort": ReliabilityPolicy.BEST_EFFORT, "reliable": ReliabilityPolicy.RELIABLE}


def sensor_subscription(reliability: str = "best_effort") -> QoSProfile:
    """The sensor-data subscription profile with the reliability named by a key of SENSOR_RELIABILITIES."""
    if reliability not in SENSOR_RELIABILITIES:
        raise ValueError(f"sensor reliability must be one of {', '.join(SENSOR_RELIABILITIES)}, not {reliability!r}")
    return QoSProfile(depth=30, history=HistoryPolicy.KEEP_LAST, reliability=SENSOR_RELIABILITIES[reliability],
                      durability=DurabilityPolicy.VOLATILE)


SENSOR_DATA_SUBSCRIPTION = sensor_subscription()

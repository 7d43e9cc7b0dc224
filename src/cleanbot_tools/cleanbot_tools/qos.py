"""The QoS profiles cleanbot's nodes share, so that publishers and subscribers of one topic always match.

LATCHED: the last message of a topic for every subscriber that comes later (maps, trajectories, /tf_static);
reliable and transient-local, as map_server and robot_state_publisher use it.
TF_STATIC_SUBSCRIPTION: /tf_static as tf2 listens to it, deep enough for every static frame of a robot.
"""
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
TF_STATIC_SUBSCRIPTION = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                    reliability=ReliabilityPolicy.RELIABLE)

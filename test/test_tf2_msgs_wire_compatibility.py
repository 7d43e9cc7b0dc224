"""/tf published by our nodes carries the same type hash as real ROS 2 Jazzy's tf2_msgs/msg/TFMessage."""
from tf2_msgs.msg import TFMessage

from cleanbot_tools.testing import wait_for

JAZZY_TF_MESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"


def _hash_text(type_hash) -> str:
    return f"RIHS{type_hash.version:02d}_{bytes(type_hash.value).hex()}"


def test_tfmessage_type_hash_equals_upstream_jazzy(ros_context):
    node = ros_context.node("hash_probe")
    node.create_publisher(TFMessage, "/tf", 10)
    info = node.get_publishers_info_by_topic("/tf")
    assert len(info) == 1
    assert _hash_text(info[0].topic_type_hash) == JAZZY_TF_MESSAGE_HASH


def test_the_simulators_tf_is_wire_compatible(ros_graph, config_dir):
    ros_graph.start_node("cleanbot_sim", "sim", params_file=config_dir / "sim.yaml", params={"real_time_factor": 2.0})
    probe = ros_graph.context.node("tf_probe")
    ros_graph.wait_for(lambda: probe.get_publishers_info_by_topic("/tf"), 30, "the simulator's /tf publisher")
    hashes = {_hash_text(i.topic_type_hash) for i in probe.get_publishers_info_by_topic("/tf")}
    assert hashes == {JAZZY_TF_MESSAGE_HASH}
    received = []
    probe.create_subscription(TFMessage, "/tf", received.append, 10)
    wait_for(lambda: received, 20, "a /tf message")
    transform = received[-1].transforms[0]
    assert (transform.header.frame_id, transform.child_frame_id) == ("odom", "base_link")

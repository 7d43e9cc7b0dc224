import pytest
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import LaserScan

from cleanbot_tools.errors import UserError
from cleanbot_tools.message_types import import_message_type, message_to_text


def test_type_names_with_and_without_msg_part_resolve():
    assert import_message_type("geometry_msgs/msg/PoseStamped") is PoseStamped
    assert import_message_type("geometry_msgs/PoseStamped") is PoseStamped


@pytest.mark.parametrize("name", ["geometry_msgs/msg/Nope", "no_such_pkg/msg/X", "justaname", "a//b"])
def test_unknown_or_malformed_type_names_are_user_errors(name):
    with pytest.raises(UserError):
        import_message_type(name)


def test_long_arrays_are_cut_with_a_count():
    scan = LaserScan(ranges=[1.0] * 100)
    scan.header.frame_id = "laser"
    text = message_to_text(scan, max_array=4)
    assert "frame_id: 'laser'" in text
    assert "ranges: [1.0, 1.0, 1.0, 1.0] ... (96 more of 100)" in text

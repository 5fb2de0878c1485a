"""The hand-packed /tf message is byte-identical to rosbags' serialization of the same TFMessage."""
import pytest

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("frame, child", [("primary", "chase"), ("primary", "target"), ("chase", "camera"),
                                          ("", "x"), ("abcdefg", "hi")])
def test_tf_message_bytes_match_the_reference_serializer(frame, child):
    from avrd_bringup.recorder import avrd_typestore
    from avrd_bringup.tfpack import transform_stamped_to_tf_message
    from avrd_ros.msg_convert import transform_to_msg

    msg = transform_to_msg(12.3456789, frame, child, (1.5, -2.25, 3.125), (0.1, -0.2, 0.3, 0.927))
    from rclpy.serialization import serialize_message

    raw = serialize_message(msg)
    store = avrd_typestore()
    ts = store.deserialize_cdr(raw, "geometry_msgs/msg/TransformStamped")
    expected = store.serialize_cdr(store.types["tf2_msgs/msg/TFMessage"](transforms=[ts]), "tf2_msgs/msg/TFMessage")
    assert transform_stamped_to_tf_message(raw) == bytes(expected)


@pytest.mark.parametrize("state", ["running", "finished", "aborted"])
def test_run_status_state_is_read_from_the_bytes(state):
    from rclpy.serialization import serialize_message

    from avrd_bringup.tfpack import run_status_state
    from avrd_msgs.msg import RunStatus
    from avrd_ros.msg_convert import header

    msg = RunStatus(header=header(3.0), cycle=7, state=state, outcome="docked", detail="x" * 13)
    assert run_status_state(serialize_message(msg)) == state

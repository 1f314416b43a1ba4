"""The QoS check that names a publisher a silent input cannot receive."""

from __future__ import annotations

from types import SimpleNamespace

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from dtwm_ros import qos_check


def _qos(reliability, durability=DurabilityPolicy.VOLATILE):
    return QoSProfile(depth=5, reliability=reliability, durability=durability)


def test_request_offered_rule():
    R, B = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
    T, V = DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE
    assert "best_effort" in qos_check.incompatibility(_qos(B), _qos(R))
    assert qos_check.incompatibility(_qos(R), _qos(B)) is None  # reliable reaches best effort
    assert qos_check.incompatibility(_qos(B), _qos(B)) is None
    assert "volatile" in qos_check.incompatibility(_qos(R, V), _qos(R, T))
    assert qos_check.incompatibility(_qos(R, T), _qos(R, V)) is None


def test_only_the_incompatible_publishers_are_named():
    R, B = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
    pubs = [SimpleNamespace(node_name="driver", node_namespace="/cam", qos_profile=_qos(B)),
            SimpleNamespace(node_name="player", node_namespace="/", qos_profile=_qos(R))]
    node = SimpleNamespace(get_publishers_info_by_topic=lambda topic: pubs)
    sub = SimpleNamespace(topic_name="/camera/image_raw", qos_profile=_qos(R))
    (found,) = qos_check.incompatible_publishers(node, sub)
    assert found.startswith("/cam/driver offers best_effort") and "best_effort/volatile" in found

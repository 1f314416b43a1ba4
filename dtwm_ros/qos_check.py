"""QoS incompatibility between an input subscription and the publishers on its topic.

The node creates its publishers and subscriptions without rclpy's default QoS event handlers
(``PredictorNode.create_publisher``): each is a waitable the executor rebuilds into its wait set
on every wake, and the node's 16 endpoints carried 32 of them, 60 % of an idle spin's cost
(1.1 ms of Python per wake, several wakes per input message at 150 messages/s). What a user
lost with them, rclpy's one-off "incompatible QoS" log line, comes back here, better placed: a
silent input's diagnostics say which publisher offers what the subscription cannot take.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, ReliabilityPolicy


def incompatibility(offered, requested) -> str | None:
    """Why a publisher offering QoS ``offered`` cannot reach a subscription requesting
    ``requested`` (reliability or durability; the DDS request-offered rule), or None."""
    if (requested.reliability == ReliabilityPolicy.RELIABLE
            and offered.reliability == ReliabilityPolicy.BEST_EFFORT):
        return "offers best_effort, the subscription requests reliable"
    if (requested.durability == DurabilityPolicy.TRANSIENT_LOCAL
            and offered.durability == DurabilityPolicy.VOLATILE):
        return "offers volatile, the subscription requests transient_local"
    return None


def incompatible_publishers(node, subscription) -> list[str]:
    """``"/node_ns/name offers ..."`` for each publisher on ``subscription``'s topic whose QoS
    it cannot receive (a graph query: cheap, made only for an input that is silent)."""
    requested = subscription.qos_profile
    found = []
    for info in node.get_publishers_info_by_topic(subscription.topic_name):
        why = incompatibility(info.qos_profile, requested)
        if why:
            who = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
            offered = info.qos_profile
            found.append(f"{who} {why} ({offered.reliability.name.lower()}/"
                         f"{offered.durability.name.lower()})")
    return found

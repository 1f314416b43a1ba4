"""Issue #29 item 1: no input can end the node (``dtwm_ros.guard``), with a real predictor.

One predictor in ``/rel_g`` runs with ``DTWM_INJECT_FAULTS`` naming every subscription, both
timers (the diagnostics tick and the autostart), the three parameter callbacks, a parameter
service, the self-evaluation's publisher and the prediction loop's start-of-prediction hook: the
first call of each raises inside its guard.
The node must come up, predict, count each fault under ``fault/callback/<name>`` in
``/diagnostics``, and go on predicting; then a camera Image with ``header.stamp.nanosec`` =
1.5e9 (which ended the process before) is dropped and reported naming the topic and field.
"""

from __future__ import annotations

import time

import pytest

pytest.importorskip("rclpy")

from harness import Injector, NodeProcess, camera_msg, resend_until, wait_for  # noqa: E402

from dtwm_msg_adapters import contract as C  # noqa: E402

NS = "rel_g"
NODE = f"/{NS}/dtwm_predictor"
SUBSCRIPTIONS = (C.TOPIC_CAMERA, *C.TOPIC_PRESSURE.values(), *C.TOPIC_JOINTS.values(),
                 C.TOPIC_TASK)
INJECTED = (*SUBSCRIPTIONS, "timer/_tick", "timer/_start", "parameters/pre_set",
            "parameters/on_set", "parameters/post_set", "get_parameters",
            "self_evaluation/publish", "self_evaluation/started")


def _fault_key(name: str) -> str:
    """The diagnostics value of the guard fault of injected ``name``."""
    if name in SUBSCRIPTIONS:
        return f"fault/callback/{NS}/{name}"
    if name == "get_parameters":
        return f"fault/callback/service/{NS}/dtwm_predictor/get_parameters"
    return f"fault/callback/{name}"


@pytest.fixture(scope="module")
def node():
    p = NodeProcess("dtwm_ros.predictor_node", "-r", f"__ns:=/{NS}", "-p",
                    "num_inference_steps:=2", "-p", "prediction_period:=1.0",
                    env={"DTWM_INJECT_FAULTS": ",".join(INJECTED)})
    inj = Injector()
    try:
        from trajectory_msgs.msg import JointTrajectory

        inj.record(f"/{NS}/{C.TOPIC_PREDICTION}", JointTrajectory)
        inj.stream(f"/{NS}")
        _publish_task(inj, "pick the cup")
        assert wait_for(lambda: inj.received[f"/{NS}/{C.TOPIC_PREDICTION}"], 150), p.output
        yield inj, p
    finally:
        inj.close()
        p.close()


def _publish_task(inj, text: str) -> None:
    """On ``task``, with the node's QoS (transient local: a volatile writer does not match)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    topic = f"/{NS}/{C.TOPIC_TASK}"
    if topic not in inj._pubs:
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        inj._pubs[topic] = inj.node.create_publisher(String, topic, qos)
    inj._pubs[topic].publish(String(data=text))


def _status(inj, since: float = 0.0):
    return inj.status(C.status_name(NODE, "predictor"), since)


def _predictions(inj) -> int:
    return len(inj.received[f"/{NS}/{C.TOPIC_PREDICTION}"])


def test_an_exception_in_each_callback_is_counted_and_the_node_keeps_predicting(node):
    from rcl_interfaces.srv import GetParameters

    inj, p = node
    # the parameter callbacks and service: the first call of each raises inside the guard
    first = inj.set_parameter(NODE, "prediction_period", 1.2)
    assert not first.successful and "internal error" in first.reason
    assert inj.set_parameter(NODE, "prediction_period", 1.0).successful  # post_set raised
    assert inj.set_parameter(NODE, "prediction_period", 1.0).successful
    inj.call(GetParameters, f"{NODE}/get_parameters", GetParameters.Request(names=["seed"]))
    assert inj.get_parameter(NODE, "seed") == 0  # the service answers again
    _publish_task(inj, "pick the cup again")
    t0 = time.monotonic()

    def all_counted():
        st = _status(inj, t0)
        return st is not None and all(_fault_key(n) in st.values for n in INJECTED)

    assert wait_for(all_counted, 60), ([n for n in INJECTED if _fault_key(n) not in
                                        _status(inj).values],
                                       inj.status(f"{NODE}: self_evaluation"), p.output[-3000:])
    st = _status(inj, t0)
    for name in INJECTED:
        assert int(st.values[_fault_key(name)]) == 1, name  # injected once, counted once
    assert wait_for(lambda: p.saw("callback raised InjectedFault"), 5), p.output
    n = _predictions(inj)
    assert wait_for(lambda: _predictions(inj) >= n + 2, 60), p.output
    assert p.proc.poll() is None and "Traceback" not in p.output, p.output


def test_a_stamp_with_nanosec_past_one_second_is_dropped_and_named(node):
    inj, p = node
    topic = f"/{NS}/{C.TOPIC_CAMERA}"
    key = f"fault/stamp/{C.TOPIC_CAMERA}"
    t0 = time.monotonic()

    def send():
        msg = camera_msg(inj.types, 1.7e9)
        msg.header.stamp.nanosec = 1_500_000_000
        inj.publish(topic, msg)

    assert resend_until(send, lambda: (st := _status(inj, t0)) is not None and key in st.values),\
        p.output
    st = _status(inj, t0)
    assert f"{topic}: header.stamp.nanosec" in st.message and "dropped" in st.message, st.message
    n = _predictions(inj)
    assert wait_for(lambda: _predictions(inj) > n, 60), p.output
    assert p.proc.poll() is None and "Traceback" not in p.output, p.output

"""Fault injection into real predictor processes (issues #13 and #14, node side).

Three processes share the test's ``ROS_DOMAIN_ID`` (unique per test process): a predictor in
``/rel_a`` started with ``autostart:=false`` (driven through the lifecycle services), one in
``/rel_b`` started as a user would, with the package's parameter YAML, an integer for a float
parameter and a remapped camera topic, and a ``planner_listener`` in ``/rel_b``. The test
process streams clean input, injects one fault class after another, and reads what the nodes
report on ``/diagnostics``. Module-scoped: the processes start once (a start costs seconds).
"""

from __future__ import annotations

import math
import signal

import numpy as np
import pytest

pytest.importorskip("rclpy")

from harness import (  # noqa: E402
    Injector,
    NodeProcess,
    camera_msg,
    joints_msg,
    pressure_msg,
    resend_until,
    wait_for,
)

from dtwm_msg_adapters import contract as C  # noqa: E402

A, B = "/rel_a/dtwm_predictor", "/rel_b/dtwm_predictor"
CLEAN_S = 1.5  # clean_period of /rel_b: how long a WARN outlives its last fault
CAMERA_B = "cam/image"  # /rel_b's camera, remapped from camera/image_raw
# The suite's time is its CPU's, and a streamed-to predictor spends a core: one prediction a
# second (none of these tests needs them faster) and no self-evaluation (a third of a core while
# it scores; tests/reliability/test_guard.py and tests/dtwm_ros/test_self_evaluation_node.py run
# it in a real process).
COMMON = ("-p", "num_inference_steps:=2", "-p", "prediction_period:=1.0",
          "-p", "self_evaluation:=false")


def predictor_name(ns: str, task: str) -> str:
    return C.status_name(f"/{ns}/dtwm_predictor", task)


@pytest.fixture(scope="module")
def graph():
    a = NodeProcess("dtwm_ros.predictor_node", "-r", "__ns:=/rel_a", "-p", "autostart:=false",
                    *COMMON)
    b = NodeProcess("dtwm_ros.predictor_node", "-r", "__ns:=/rel_b", "--params-file",
                    "config/predictor.yaml", *COMMON, "-p", "guidance_scale:=6",
                    "-p", f"clean_period:={CLEAN_S}", "-r", f"camera/image_raw:={CAMERA_B}")
    listener = NodeProcess("dtwm_ros.planner_listener", "-r", "__ns:=/rel_b")
    inj = Injector()
    try:
        from trajectory_msgs.msg import JointTrajectory

        for ns in ("rel_a", "rel_b"):
            inj.record(f"/{ns}/{C.TOPIC_PREDICTION}", JointTrajectory)
        assert wait_for(lambda: inj.status(predictor_name("rel_b", "predictor")) is not None
                        and inj.status(predictor_name("rel_b", "predictor")).values["state"]
                        not in (C.STATE_LOADING, C.STATE_UNCONFIGURED), 150), b.output
        inj.stream("/rel_b", camera_topic=CAMERA_B)
        assert wait_for(lambda: inj.received[f"/rel_b/{C.TOPIC_PREDICTION}"], 60), b.output
        yield inj, a, b, listener
    finally:
        inj.close()
        for p in (listener, b, a):  # all at once: each takes a moment to tear down
            if p.proc.poll() is None:
                p.proc.send_signal(signal.SIGINT)
        for p in (listener, b, a):
            p.close()


def _predictor(inj, ns="rel_b", since=0.0):
    return inj.status(predictor_name(ns, "predictor"), since)


def _clean(inj, since):
    st = _predictor(inj, since=since)
    return st is not None and st.level_name == "ok"


# ---------------------------------------------------------------------------- contract
def test_two_namespaces_report_under_their_own_names_at_1hz(graph):
    import time

    inj, a, b, _ = graph
    t0 = time.monotonic()
    assert wait_for(lambda: len(inj.arrivals(predictor_name("rel_a", "predictor"), t0)) >= 3, 6)
    for ns in ("rel_a", "rel_b"):
        for task in C.DIAG_TASKS:
            st = inj.status(predictor_name(ns, task))
            assert st is not None, (ns, task)
            assert st.hardware_id, (ns, task)
    gaps = np.diff(inj.arrivals(predictor_name("rel_a", "predictor"), t0))
    assert (gaps < 1.6).all(), gaps  # at least once per second, also while unconfigured
    assert _predictor(inj, "rel_a").values["state"] == C.STATE_UNCONFIGURED


def test_params_file_an_int_for_a_float_and_a_remap(graph):
    inj, _, b, _ = graph
    assert inj.get_parameter(B, "guidance_scale") == 6.0  # -p guidance_scale:=6 did not crash
    assert inj.get_parameter(B, "camera_depth") == 5  # from config/predictor.yaml
    assert "Traceback" not in b.output
    # predictions came from the remapped camera topic
    assert inj.received[f"/rel_b/{C.TOPIC_PREDICTION}"]
    res = inj.set_parameter(B, "prediction_period", 2)  # an int at run time too
    assert res.successful, res.reason
    assert inj.get_parameter(B, "prediction_period") == 2.0
    bad = inj.set_parameter(B, "guidance_scale", -1.0)
    assert not bad.successful and "guidance_scale" in bad.reason
    inj.set_parameter(B, "prediction_period", 1.0)


def test_planner_listener_runs_beside_two_predictors(graph):
    inj, _, _, listener = graph
    assert wait_for(lambda: listener.saw("prediction at t_K="), 30), listener.output


# ---------------------------------------------------------------------------- faults
def _bad_messages(types, t: float) -> dict[str, list]:
    wrong_enc = camera_msg(types, t)
    wrong_enc.encoding = "yuv422"
    short = camera_msg(types, t)
    del short.data[100:]
    raster20 = pressure_msg(types, "left", t)
    raster20.height = raster20.width = 20
    five = joints_msg(types, t)
    from dtwm_msg_adapters.joints import joints_to_pose_array

    five = joints_to_pose_array(np.ones((21, 3)), types=types, stamp=t)
    five.poses = five.poses[:5]
    nan = joints_to_pose_array(np.ones((21, 3)), types=types, stamp=t)
    nan.poses[3].position.x = math.nan
    return {CAMERA_B: [wrong_enc, short], C.TOPIC_PRESSURE["left"]: [raster20],
            C.TOPIC_JOINTS["left"]: [five], C.TOPIC_JOINTS["right"]: [nan]}


MALFORMED = {  # fault key -> what the message must name
    f"dropped/{C.TOPIC_CAMERA}": "Image",
    f"dropped/{C.TOPIC_PRESSURE['left']}": "Image",
    f"dropped/{C.TOPIC_JOINTS['left']}": "PoseArray.poses",
    f"invalid/{C.TOPIC_JOINTS['right']}": "PoseArray.poses",
}


def test_malformed_messages_of_each_input_are_named_counted_and_clear(graph):
    import time

    inj, _, b, _ = graph
    t0 = time.monotonic()
    def send():
        for topic, msgs in _bad_messages(inj.types, 1.0e9).items():
            for m in msgs:
                inj.publish(f"/rel_b/{topic}", m)

    def reported():  # both bad camera messages counted: a status can fall between the two
        st = _predictor(inj, since=t0)
        return (st is not None and all(f"fault/{k}" in st.values for k in MALFORMED)
                and int(st.values[f"fault/dropped/{C.TOPIC_CAMERA}"]) >= 2)

    assert resend_until(send, reported), _predictor(inj).values
    st = _predictor(inj, since=t0)
    assert st.level_name == "warn"
    for key, field in MALFORMED.items():
        assert field in st.message, (key, st.message)
    assert int(st.values[f"fault/dropped/{C.TOPIC_CAMERA}"]) >= 2
    left = inj.status(predictor_name("rel_b", "left hand"), t0)
    assert left.level_name == "warn" and "glove/left/pressure" in left.message
    # item 1: WARN returns to OK once the input has been clean for clean_period
    t1 = time.monotonic()
    assert wait_for(lambda: _clean(inj, t1), CLEAN_S + 4), _predictor(inj).message
    # the log line travels by the child's stdout, the status by DDS: either may arrive first
    assert wait_for(lambda: b.saw("clean again"), 5), b.output


@pytest.mark.parametrize("kind", ["zero", "negative"])
def test_zero_and_negative_stamps_are_dropped_and_reported(graph, kind):
    import time

    inj, _, _, _ = graph
    t0 = time.monotonic()
    stamp = 0.0 if kind == "zero" else -5.0
    key = f"fault/stamp/{C.TOPIC_PRESSURE['right']}"
    assert resend_until(
        lambda: inj.publish(f"/rel_b/{C.TOPIC_PRESSURE['right']}",
                            pressure_msg(inj.types, "right", stamp)),
        lambda: (st := _predictor(inj, since=t0)) is not None and key in st.values
        and kind in st.message), _predictor(inj).message
    right = inj.status(predictor_name("rel_b", "right hand"), t0)
    assert right.level_name == "warn"


def test_duplicated_stamps_are_reported(graph):
    import time

    inj, _, _, _ = graph
    t0 = time.monotonic()
    before = _predictor(inj).values.get("window/camera/duplicate", "0")
    inj.pause("/rel_b")
    t = 1.80e9

    def counted():
        st = _predictor(inj, since=t0)
        return (st is not None and "camera/duplicate" in st.message
                and int(st.values.get("window/camera/duplicate", 0)) >= int(before) + 2)

    def send():  # the same frame three times
        for _ in range(3):
            inj.publish(f"/rel_b/{CAMERA_B}", camera_msg(inj.types, t))

    assert resend_until(send, counted), _predictor(inj).message
    inj.stream("/rel_b", camera_topic=CAMERA_B, t0=1.81e9)


def test_silence_is_reported_every_second_and_clears(graph):
    import time

    inj, _, _, _ = graph
    inj.pause("/rel_b")
    t0 = time.monotonic()
    time.sleep(2.5)
    arrivals = inj.arrivals(predictor_name("rel_b", "predictor"), t0)
    assert len(arrivals) >= 2  # diagnostics do not go quiet when the input does (item 2)
    st = _predictor(inj, since=t0)
    assert st.level_name == "warn"
    assert f"/rel_b/{CAMERA_B}: silent" in st.message  # the resolved (remapped) name
    # a best-effort camera driver that this reliable subscription cannot receive is named
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image
    driver = inj.node.create_publisher(Image, f"/rel_b/{CAMERA_B}", qos_profile_sensor_data)
    t_qos = time.monotonic()

    def named():
        st = _predictor(inj, since=t_qos)
        return st is not None and "incompatible QoS: /reliability_injector offers best_effort" \
            in st.message

    assert wait_for(named, 10), _predictor(inj).message
    # The driver is kept, unused, until the graph goes: destroying it while the executors spin
    # twice left graph B unanswered for the rest of the module (loaded machines, sessions 21
    # and 22). It cannot reach the reliable subscription, so it changes nothing below.
    inj.keep(driver)
    inj.stream("/rel_b", camera_topic=CAMERA_B, t0=1.82e9)
    t1 = time.monotonic()

    def silence_cleared():  # the input's own silence; a loaded machine may add missing slots
        st = _predictor(inj, since=t1)
        return st is not None and "silent" not in st.message

    assert wait_for(silence_cleared, CLEAN_S + 6), _predictor(inj).message


@pytest.mark.parametrize("rate,jitter", [(15.0, 0.0), (60.0, 0.0), (30.0, 0.004)])
def test_jittered_stamps_and_other_camera_rates_still_predict(graph, rate, jitter):
    inj, _, _, _ = graph
    rng = np.random.default_rng(0)
    t0 = 1.83e9 + rate * 1e6 + jitter * 1e8  # each case later than the one before

    def stamps(i):
        return t0 + i / rate + (rng.uniform(-jitter, jitter) if jitter else 0.0)

    topic = f"/rel_b/{C.TOPIC_PREDICTION}"
    inj.pause("/rel_b")
    inj.stream("/rel_b", camera_topic=CAMERA_B, rate=rate, stamps=stamps)
    assert wait_for(lambda: any(_period(m) is not None and abs(_period(m) - 1 / rate) < 2e-3
                                and _stamp(m) > t0 for m in inj.received[topic]), 30), \
        [_period(m) for m in inj.received[topic][-3:]]


def _period(msg) -> float | None:
    from dtwm_msg_adapters.prediction import msg_to_prediction

    return msg_to_prediction(msg).period


def _stamp(msg) -> float:
    from dtwm_msg_adapters.types import stamp_to_sec

    return stamp_to_sec(msg.header.stamp)


def test_a_sampler_change_cancels_a_long_prediction(graph):
    import time

    inj, _, b, _ = graph
    topic = f"/rel_b/{C.TOPIC_PREDICTION}"
    assert inj.set_parameter(B, "num_inference_steps", 1000).successful
    assert wait_for(lambda: _predictor(inj).values["state"] == C.STATE_PREDICTING, 10)
    time.sleep(1.0)  # a 1000-step prediction has started and would take minutes
    n = len(inj.received[topic])
    t0 = time.monotonic()
    assert inj.set_parameter(B, "num_inference_steps", 2).successful
    assert wait_for(lambda: len(inj.received[topic]) > n, 20)
    assert time.monotonic() - t0 < 20
    assert wait_for(lambda: int(_predictor(inj).values["predictions_cancelled"]) >= 1, 3)
    assert wait_for(lambda: b.saw("running prediction cancelled"), 5), b.output


def test_paced_frames_are_released_a_camera_period_apart(graph):
    import time

    from sensor_msgs.msg import Image

    inj, _, _, _ = graph
    topic = f"/rel_b/{C.TOPIC_PREDICTED_FRAMES}"
    inj.record(topic, Image)
    assert wait_for(lambda: len(inj.arrived[topic]) >= 36, 30)
    burst = np.diff(inj.arrived[topic][-30:])
    assert inj.set_parameter(B, "frames_mode", "paced").successful
    time.sleep(0.5)  # frames of a burst already in flight
    n = len(inj.arrived[topic])
    assert wait_for(lambda: len(inj.arrived[topic]) >= n + 20, 30)
    paced = np.diff(inj.arrived[topic][n:])
    assert inj.set_parameter(B, "frames_mode", "burst").successful
    # A burst goes out back to back; paced frames about one camera period (1/30 s) apart. The
    # mean, not the median: a busy receiver takes 900 KB frames in bunches (a median of 19 ms
    # was seen), which moves single gaps but not their average.
    assert np.mean(paced) > 0.02 > np.median(burst), (np.mean(paced), np.median(burst))


# -------------------------------------------------------------------------- lifecycle
def test_lifecycle_round_trip_through_the_standard_services(graph):
    import time

    inj, a, _, _ = graph
    inj.pause("/rel_b")  # /rel_b idle: the two cores go to /rel_a's model load
    topic = f"/rel_a/{C.TOPIC_PREDICTION}"
    assert inj.get_state(A) == "unconfigured"
    status = _predictor(inj, "rel_a")
    assert float(status.values["rss_mib"]) > 0  # figures: benchmarks/lifecycle_rss.py
    # started as `ros2 run` starts it, with no profile set: the package's (dtwm_ros.dds_profile)
    assert status.values["dds_profile"].endswith("config/fastdds_camera.xml")
    assert inj.change_state(A, "configure")
    assert inj.get_state(A) == "inactive"
    t = time.monotonic()
    assert wait_for(lambda: (st := _predictor(inj, "rel_a", t)) is not None
                    and st.values["state"] == C.STATE_INACTIVE, 4)
    inj.stream("/rel_a")
    time.sleep(1.5)
    assert not inj.received[topic]  # inactive: no output
    assert inj.change_state(A, "activate") and inj.get_state(A) == "active"
    assert wait_for(lambda: inj.received[topic], 60), a.output
    assert inj.change_state(A, "deactivate") and inj.get_state(A) == "inactive"
    time.sleep(0.5)  # a prediction already being published may still land
    n = len(inj.received[topic])
    time.sleep(2.0)
    assert len(inj.received[topic]) == n  # deactivated: output stops, the model stays
    t = time.monotonic()
    assert wait_for(lambda: (st := _predictor(inj, "rel_a", t)) is not None
                    and st.values["model"] == "bundled-default", 4)
    assert inj.change_state(A, "cleanup") and inj.get_state(A) == "unconfigured"
    inj.pause("/rel_a")
    t = time.monotonic()
    assert wait_for(lambda: (st := _predictor(inj, "rel_a", t)) is not None
                    and st.values["state"] == C.STATE_UNCONFIGURED and st.values["model"] == "", 4)
    assert inj.change_state(A, "shutdown") and inj.get_state(A) == "finalized"
    assert a.interrupt() == 0 and "Traceback" not in a.output, a.output

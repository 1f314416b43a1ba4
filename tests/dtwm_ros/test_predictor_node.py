"""The predictor node end to end, with real rclpy and Fast DDS in the test process.

A synthetic episode is converted to a bag and replayed into a running predictor that loads the
bundled checkpoint; a separate subscriber checks what comes out. Every wait is bounded;
``ROS_DOMAIN_ID`` is unique per test process (tests/conftest.py).
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from waits import resend_until  # noqa: E402
from waits import wait_for as _wait  # noqa: E402

from dtwm_data import keys  # noqa: E402
from dtwm_msg_adapters import contract as C  # noqa: E402
from dtwm_ros.spin import BackgroundSpin  # noqa: E402

FAST_STEPS = 4  # denoising steps in these tests: the wiring, not the sampler, is under test


def synthetic_bag(root, seed: int, frames: int):
    """A bag of one synthetic episode of ``frames`` frames (corpus ``seed``) under ``root``."""
    from dtwm_bags.convert import convert_episode
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    (ep,) = synthesize_corpus(root / "egotouch", config=SynthConfig(episodes=1, seed=seed,
                                                                   frames=(frames, frames)))
    convert_episode(ep, root / "episode_bag")
    return root / "episode_bag"


@pytest.fixture(scope="module")
def episode_bag(tmp_path_factory):
    return synthetic_bag(tmp_path_factory.mktemp("node_corpus"), seed=3, frames=75)


class Graph:
    """One rclpy context with the predictor, a recorder and helpers spinning in a thread."""

    def __init__(self, **params):
        from dtwm_ros.prediction_recorder import PredictionRecorder
        from dtwm_ros.predictor_node import PredictorNode

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.node = PredictorNode(context=self.context, parameter_overrides=overrides)
        self.recorder = PredictionRecorder(context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=3, context=self.context)
        self.nodes = [self.node, self.recorder]
        self.executor.add_node(self.node)
        self.executor.add_node(self.recorder)
        self.spinner = BackgroundSpin(self.executor)

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def close(self):
        self.spinner.stop()
        for n in self.nodes:  # the predictor's destroy_node stops (and joins) its model thread
            n.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _replay(bag, *extra: str) -> None:
    """Play the bag with the replay executable in its own process, as a user would (an
    in-process player competes with the predictor for the GIL and starves it)."""
    out = subprocess.run([sys.executable, "-m", "dtwm_ros.replay_node", str(bag),
                          "--wait-for-subscribers", "10", "--delay", "0.5", *extra],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.fixture
def replayed(episode_bag):
    # per test, not per module: a graph left up would receive the next test's replay and bad
    # messages too (same domain, same topics) and predict beside it, for nothing
    graph = Graph(num_inference_steps=FAST_STEPS, prediction_period=0.8)
    try:
        assert _wait(lambda: graph.node.loop.bundle is not None, 120), \
            graph.node.loop.load_error
        _replay(episode_bag)
        _wait(lambda: len(graph.recorder.complete()) >= 2, 90)
        yield graph, episode_bag
    finally:
        graph.close()


def test_each_prediction_is_36_frames_one_plan_and_diagnostics(replayed):
    from dtwm_bags.reader import read_bag_episode
    from dtwm_msg_adapters.prediction import frame_offsets_ns

    graph, bag = replayed
    done = graph.recorder.complete()
    assert len(done) >= 2, f"only {len(done)} complete predictions"
    # a frame's overlay marks each hand predicted visible in it (nothing for a hidden hand, so
    # a prediction whose hands were never located has none); it follows its frame, so on a
    # loaded machine the last may still be on its way when the fixture returns
    def visible_hands(rec):  # predicted frame stamp -> hands predicted visible there
        return {rec.t_k_ns + int(o): int(v.sum()) for o, v in zip(rec.planner.frame_offsets_ns,
                                                                 rec.planner.visible)}

    def drawn(rec):
        return {stamp for stamp, n in visible_hands(rec).items() if n}
    _wait(lambda: all(drawn(r) <= set(r.overlays) for r in done), 20)
    # A hand with joints at t_K is followed into the predicted frames. Every frame of this bag
    # has a hand detected, so a prediction with none at t_K had its joints miss the window (a
    # loaded machine delays them): it rightly locates no hand, and says why.
    seen = [r for r in done if r.planner.observed_visible is not None and r.planner.observed_visible.any()]
    for r in seen:
        assert drawn(r), f"the prediction at t_K {r.t_k_ns} had a hand at t_K and located none"
    assert seen or all(r.planner.joints_missing.sum() > 0 for r in done), \
        "no prediction had a hand at t_K, and none reports its joints missing"
    ep = read_bag_episode(bag, frames=False)
    camera_stamps = {int(s) for s in ep.stamps_ns[C.TOPIC_CAMERA]}
    # frames_size "checkpoint": the size the checkpoint names (the bundled model's 144x192)
    h, w = graph.node.loop.bundle.predictor.publish_hw
    assert (h, w) == (144, 192)
    period = 1.0 / keys.FPS
    for rec in done:
        frames = rec.ordered_frames()
        assert len(frames) == keys.PREDICT_FRAMES
        assert all(f.shape == (h, w, 3) and f.dtype == np.uint8 for f in frames)
        plan = rec.planner
        assert plan.num_frames == keys.PREDICT_FRAMES
        assert abs(plan.period - period) < 1e-5  # the observed period (stamps in ms steps)
        # frame i is stamped t_K + i * period exactly (integer nanoseconds)
        stamps = np.array(sorted(rec.frames)) - rec.t_k_ns
        np.testing.assert_array_equal(stamps, frame_offsets_ns(plan.period, keys.PREDICT_FRAMES))
        np.testing.assert_allclose(stamps, np.arange(1, 37) * period * 1e9, rtol=1e-4)
        assert rec.t_k_ns in camera_stamps  # t_K is the stamp of an observed frame
        for hand in keys.HANDS:
            s = rec.diagnostics[C.DIAG_TASK_HAND[hand]]
            for key in (C.DIAG_KEY_RELEASE, C.DIAG_KEY_RELEASE_CHUNK2):
                p = s.number(key)
                assert 0.0 <= p <= 1.0, (hand, key, p)
            assert s.flag(C.DIAG_KEY_IN_CONTACT) in (True, False)
            assert math.isfinite(s.number(C.DIAG_KEY_FORCE))
            # one contact record: the planner message says what the diagnostics say
            c = plan.contact(hand)
            assert s.flag(C.DIAG_KEY_IN_CONTACT) == c.in_contact
            assert s.number(C.DIAG_KEY_FORCE) == pytest.approx(c.force, rel=1e-5)
        pred = rec.diagnostics[C.DIAG_TASK_PREDICTOR]
        assert pred.number(C.DIAG_KEY_LATENCY) > 0
        assert pred.values[C.DIAG_KEY_MODEL] == "bundled-default"
        assert pred.values[C.DIAG_KEY_DEVICE] == "cpu"
        # the model in its own process (model_process, the default), and that process's memory
        assert int(pred.values["model_pid"]) == graph.node.loop.bundle.predictor.pid
        assert pred.number("model_rss_mib") > 100
        # the latency budget, stage by stage, on the status stamped t_K (ms, this prediction's)
        n_steps = graph.node.cfg["num_inference_steps"]
        stages = ["window", "queue", "inputs", "cache", "decode", "outputs", "publish", "total"]
        for stage in stages + [f"step_{i}" for i in range(1, n_steps + 1)]:
            assert pred.number(f"timing/{stage}_ms") >= 0.0, stage
        assert f"timing/step_{n_steps + 1}_ms" not in pred.values
        assert pred.number(C.DIAG_KEY_LATENCY) >= pred.number("timing/publish_ms")
        # the overlay: markers stamped like each predicted frame, and on the camera at t_K
        assert set(rec.overlays) <= set(rec.frames)
        # (a later prediction's camera overlay may share a frame's stamp, hence <=)
        assert drawn(rec) <= set(rec.overlays), "no ImageMarker overlay for a visible hand"
        hands = visible_hands(rec)
        for stamp, markers in rec.overlays.items():  # one circle per visible hand at least
            assert len(markers) >= hands[stamp]
    # exactly one planner message and one diagnostics array per prediction
    assert len({r.t_k_ns for r in done}) == len(done)
    assert graph.node.loop.predictions >= len(done)


def _bad_messages(types, t0: float):
    from dtwm_msg_adapters.image import array_to_image, rgb_to_image
    from dtwm_msg_adapters.joints import joints_to_pose_array
    from dtwm_msg_adapters.types import make_header

    rgb = np.zeros((48, 64, 3), np.uint8)
    wrong_enc = rgb_to_image(rgb, types=types, stamp=t0)
    wrong_enc.encoding = "yuv422"
    short = rgb_to_image(rgb, types=types, stamp=t0 + 0.01)
    del short.data[100:]
    raster20 = array_to_image(np.zeros((20, 20), np.float32), "32FC1", types=types, stamp=t0)
    five = joints_to_pose_array(np.ones((21, 3)), types=types, stamp=t0)
    five.poses = five.poses[:5]
    nan_joints = joints_to_pose_array(None, types=types, stamp=t0)
    nan_joints.poses = joints_to_pose_array(np.ones((21, 3)), types=types, stamp=t0).poses
    nan_joints.poses[3].position.x = float("nan")
    nan_joints.header = make_header(t0, C.CAMERA_FRAME_ID, types)
    return {
        C.TOPIC_CAMERA: [wrong_enc, short],
        C.TOPIC_PRESSURE["left"]: [raster20],
        C.TOPIC_JOINTS["left"]: [five],
        C.TOPIC_JOINTS["right"]: [nan_joints],
    }


def test_malformed_inputs_leave_the_node_alive_and_reported(episode_bag):
    from geometry_msgs.msg import PoseArray
    from sensor_msgs.msg import Image

    from dtwm_msg_adapters.types import ros_types

    graph = Graph(num_inference_steps=FAST_STEPS, prediction_period=0.8)
    try:
        assert _wait(lambda: graph.node.loop.bundle is not None, 120)
        pub_node = graph.add(rclpy.create_node("bad_publisher", context=graph.context))
        pubs = {t: pub_node.create_publisher(PoseArray if "joints" in t else Image, t, 10)
                for t in (C.TOPIC_CAMERA, C.TOPIC_PRESSURE["left"],
                          C.TOPIC_JOINTS["left"], C.TOPIC_JOINTS["right"])}
        assert _wait(lambda: all(p.get_subscription_count() for p in pubs.values()), 10)
        expected = {C.TOPIC_CAMERA: 2, C.TOPIC_PRESSURE["left"]: 1,
                    C.TOPIC_JOINTS["left"]: 1, C.TOPIC_JOINTS["right"]: 1}
        counts = graph.node.health.counts

        def all_counted():
            return all(counts().get(f"dropped/{t}", 0) + counts().get(f"invalid/{t}", 0) >= n
                       for t, n in expected.items())

        def send():
            for topic, msgs in _bad_messages(ros_types(), 1.0e9).items():
                for m in msgs:
                    pubs[topic].publish(m)

        # side streams are best effort, and a loaded machine drops some
        assert resend_until(send, all_counted), counts()
        _replay(episode_bag)
        assert _wait(lambda: len(graph.recorder.complete()) >= 1, 90), "no prediction after bad input"
        # Stamps going back: the same bag again restarts the window, and predictions resume.
        before = graph.node.loop.predictions
        _replay(episode_bag)
        assert _wait(lambda: graph.node.loop.predictions > before, 90), "none after the jump back"
        assert graph.node.window.counters().get("restarts", 0) >= 1
        # every drop is still counted after its WARN cleared (the diagnostics' fault/<key>;
        # what /diagnostics says is tested on real processes in tests/reliability)
        assert all(counts().get(f"dropped/{t}", 0) + counts().get(f"invalid/{t}", 0) >= n
                   for t, n in expected.items())
        # Parameters: a bad value is refused with a reason and not applied; a good one applies.
        (bad,) = graph.node.set_parameters([Parameter("guidance_scale", value=-1.0)])
        assert not bad.successful and "guidance_scale" in bad.reason
        assert graph.node.get_parameter("guidance_scale").value != -1.0
        (ro,) = graph.node.set_parameters([Parameter("device", value="cuda")])
        assert not ro.successful and graph.node.cfg["device"] == "cpu"
        (good,) = graph.node.set_parameters([Parameter("num_inference_steps", value=3)])
        assert good.successful and graph.node.cfg["num_inference_steps"] == 3
    finally:
        graph.close()

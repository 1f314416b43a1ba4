"""Done-when test of issue #16: over a replayed held-out episode, the node's self-evaluation
figures agree with offline scoring (the evaluation library) of the same predicted frames
against the same ground-truth frames, read from the bag. Also the spread outputs of
``num_samples`` 2. Real rclpy and Fast DDS in the test process, the replay in its own; every
wait is bounded; ``ROS_DOMAIN_ID`` is unique per test process (tests/conftest.py)."""

from __future__ import annotations

import threading

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from online_reference import offline_scores  # noqa: E402
from test_predictor_node import Graph, _replay, synthetic_bag  # noqa: E402
from waits import wait_for  # noqa: E402

from dtwm_data import keys  # noqa: E402
from dtwm_msg_adapters import contract as C  # noqa: E402


@pytest.fixture(scope="module")
def heldout_bag(tmp_path_factory):
    # seed 1: an episode the bundled default never saw (it trains on seed 0)
    return synthetic_bag(tmp_path_factory.mktemp("self_eval"), seed=1, frames=130)


class Listener:
    """Records ``dtwm/self_evaluation`` and ``dtwm/prediction_spread``."""

    def __init__(self, graph):
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import Image

        self.node = graph.add(rclpy.create_node("self_eval_listener", context=graph.context))
        self.lock = threading.Lock()
        self.scored, self.spread = [], []
        self.node.create_subscription(DiagnosticArray, C.TOPIC_SELF_EVALUATION,
                                      lambda m: self._keep(self.scored, m), 10)
        self.node.create_subscription(Image, C.TOPIC_PREDICTION_SPREAD,
                                      lambda m: self._keep(self.spread, m), 10)

    def _keep(self, where, msg):
        with self.lock:
            where.append(msg)


@pytest.fixture(scope="module")
def replayed(heldout_bag):
    # a camera queue deeper than any stall of a loaded machine: this test is about agreement
    # with offline scoring, and a prediction one of whose 36 frames is lost is (by design) dropped
    graph = Graph(prediction_period=0.8, num_samples=2, camera_depth=60)
    listener = Listener(graph)
    try:
        assert wait_for(lambda: graph.node.loop.bundle is not None, 120), \
            graph.node.loop.load_error
        # half speed: on a loaded CI machine the node then loses no camera frame (a prediction
        # one of whose 36 frames never arrives is dropped, by design)
        _replay(heldout_bag, "--rate", "0.5")
        se, loop = graph.node.self_eval, graph.node.loop
        # the bag is played out: once no prediction is running or pending, every prediction
        # has been scored (or dropped) and its message is in
        wait_for(lambda: not loop.busy and se.idle and se.evaluator.scored >= 1
                 and len(listener.scored) == se.evaluator.scored, 90)
        yield graph, listener, heldout_bag
    finally:
        graph.close()


def _offline(rec, ep, published_hw, located):
    """Offline scores of a recorded prediction and of frame K held, from the bag's frames and
    joints. ``located``: where the node had a hand's joints (a best-effort joints message lost
    on the way leaves that frame without a ground-truth hand location on both sides)."""
    from dtwm_model.network.inputs import frames_to_tensor, to_uint8

    stamps = ep.stamps_ns[C.TOPIC_CAMERA]
    k = int(np.flatnonzero(stamps == rec.t_k_ns)[0])
    n = keys.PREDICT_FRAMES
    gt, joints = ep.frames[k + 1:k + 1 + n], ep.joints[k:k + 1 + n]
    valid = ep.joints_valid[k:k + 1 + n] & located
    held = to_uint8(frames_to_tensor(ep.frames[k][None], published_hw))  # what the node held
    pred = np.stack(rec.ordered_frames())
    hw = ep.frames.shape[1:3]
    return (offline_scores(pred, gt, joints, valid, hw),
            offline_scores(np.repeat(held, n, axis=0), gt, joints, valid, hw))


def test_the_nodes_self_evaluation_agrees_with_offline_scoring_of_the_bag(replayed):
    from dtwm_bags.reader import read_bag_episode
    from dtwm_eval.online_scores import METRICS, skill, summarise
    from dtwm_msg_adapters.diagnostics import read_diagnostics
    from dtwm_msg_adapters.self_evaluation import find_self_evaluation

    graph, listener, bag = replayed
    ev = graph.node.self_eval.evaluator
    items = ev.running.items()
    assert len(items) >= 1, f"only {len(items)} scored; dropped {ev.dropped}: {ev.last_drop}"
    ep = read_bag_episode(bag)
    recorded = {r.t_k_ns: r for r in graph.recorder.complete()}
    predictor = graph.node.loop.bundle.predictor
    published_hw = predictor.publish_hw  # the bundled model names its size
    offline = {}
    for item in items:
        # t_K went through float seconds: the recorded prediction within a microsecond
        t_k_ns = min(recorded, key=lambda t: abs(t - item.t_k * 1e9))
        assert abs(t_k_ns - item.t_k * 1e9) < 1e3, f"prediction at {item.t_k} not recorded"
        rec = recorded[t_k_ns]
        offline[item.t_k] = _offline(rec, ep, published_hw, item.hands_located)
        model, held = offline[item.t_k]
        for m in METRICS:  # in memory: float tolerance
            np.testing.assert_allclose(item.model[m], model[m], rtol=1e-9, equal_nan=True)
            np.testing.assert_allclose(item.held[m], held[m], rtol=1e-9, equal_nan=True)
    assert np.isfinite([items[0].model[m] for m in METRICS]).sum() >= 4
    # what a planner reads: each message's newest scores and the running figures
    with listener.lock:
        messages = list(listener.scored)
    readings = [find_self_evaluation(read_diagnostics(m)) for m in messages]
    assert len(messages) == len(items), (ev.counters(), [i.t_k for i in items],
                                         [(r.t_k, r.count("recent/n/psnr")) for r in readings])
    for msg in messages:
        reading = find_self_evaluation(read_diagnostics(msg))
        t_k = reading.t_k
        assert msg.header.stamp.sec == int(t_k)  # stamped t_K of the prediction it scores
        model, held = offline[t_k]
        for m in METRICS:  # 6 significant digits on the wire: rounding <= 5e-6 relative
            np.testing.assert_allclose(reading.last(m, "model"), model[m], rtol=5e-6, equal_nan=True)
            np.testing.assert_allclose(reading.last(m, "held"), held[m], rtol=5e-6, equal_nan=True)
    final = find_self_evaluation(read_diagnostics(messages[-1]))
    want = summarise([type(items[0])(t_k=t, model=a, held=b, skill=skill(a, b))
                      for t, (a, b) in offline.items()])
    for m in METRICS:
        np.testing.assert_allclose(final.recent(m), want[m].skill, rtol=5e-6, atol=1e-9,
                                   equal_nan=True)
        np.testing.assert_allclose(final.recent(m, "beat"), want[m].beat, rtol=5e-6, equal_nan=True)
        assert final.count(f"recent/n/{m}") == want[m].n
    # the 1 Hz diagnostics carry the same status
    assert graph.node._diagnostics(0.0).status[-1].name.endswith(C.DIAG_TASK_SELF_EVAL)


def test_two_samples_publish_a_spread_image_and_a_position_spread(replayed):
    graph, listener, _ = replayed
    done = graph.recorder.complete()
    predictor = graph.node.loop.bundle.predictor
    published_hw = predictor.publish_hw  # the bundled model names its size
    with listener.lock:
        spread = list(listener.spread)
    assert spread, "no dtwm/prediction_spread image"
    stamps = {int(m.header.stamp.sec) * 10**9 + int(m.header.stamp.nanosec) for m in spread}
    assert done and {r.t_k_ns for r in done} <= stamps  # one image per prediction, at t_K
    assert all(m.encoding == "mono8" and (m.height, m.width) == published_hw for m in spread)
    for rec in done:
        for hand in keys.HANDS:
            values = rec.planner.extra[f"{hand}/position_spread_px"]
            assert values.shape == (keys.PREDICT_FRAMES + 1,) and np.isnan(values[0])
    item = graph.node.self_eval.evaluator.running.items()[0]
    assert np.isfinite(item.extra["spread/pixel"]) and item.extra["spread/pixel"] >= 0

"""Issue #29 item 2: Ctrl-C once, twice or three times, at each point of a predictor's life.

Points: while the model loads (``tests/reliability/test_startup.py``), the moment configure
ends ("model loaded": activation follows), mid-prediction (a 40-step prediction takes seconds),
and while paced frames are going out (a pacer releases 36 frames over 1.2 s after each
prediction). Every case must exit 0 (one press: clean teardown) or 130 (a later press: at
once), with no traceback and no ``RCLError`` line. One process per case, each in its own
namespace; the input stream is shared.
"""

from __future__ import annotations

import itertools
import signal
import time

import pytest

pytest.importorskip("rclpy")

from harness import Injector, NodeProcess, wait_for  # noqa: E402

from dtwm_msg_adapters import contract as C  # noqa: E402

_names = itertools.count()


@pytest.fixture(scope="module")
def injector():
    inj = Injector()
    try:
        yield inj
    finally:
        inj.close()


def assert_clean_exit(p: NodeProcess, rc: int, presses: int) -> None:
    assert rc in ((0,) if presses == 1 else (0, 130)), (rc, p.output)
    for bad in ("Traceback", "RCLError", "KeyboardInterrupt", "never retrieved"):
        assert bad not in p.output, (bad, p.output)


def press(p: NodeProcess, presses: int, gap: float) -> int:
    for _ in range(presses):
        p.proc.send_signal(signal.SIGINT)
        time.sleep(gap)
    return p.wait_exit(30)


def _started(injector, *params: str, paced: bool = False):
    from trajectory_msgs.msg import JointTrajectory

    ns = f"/rel_s{next(_names)}"
    args = ["-r", f"__ns:={ns}", "-p", "prediction_period:=0.5", *params]
    if paced:
        args += ["-p", "frames_mode:=paced"]
    p = NodeProcess("dtwm_ros.predictor_node", *args)
    injector.record(f"{ns}/{C.TOPIC_PREDICTION}", JointTrajectory)
    return ns, p


# Each case starts a predictor (a model load): one to three presses spread over the points,
# the load's own cases in test_startup.py.
@pytest.mark.parametrize("presses,gap", [(2, 0.02)])
def test_ctrl_c_as_configure_ends(injector, presses, gap):
    _, p = _started(injector, "-p", "num_inference_steps:=2")
    try:
        assert wait_for(lambda: p.saw("model loaded"), 120), p.output
        rc = press(p, presses, gap)
    finally:
        p.close()
    assert_clean_exit(p, rc, presses)


@pytest.mark.parametrize("presses,gap", [(1, 0.0), (3, 0.01)])
def test_ctrl_c_mid_prediction(injector, presses, gap):
    # 1000 steps take minutes on any machine (40 once ended within the 3 s below on a quiet one)
    ns, p = _started(injector, "-p", "num_inference_steps:=1000")
    try:
        injector.stream(ns)
        assert wait_for(lambda: p.saw("model loaded"), 120), p.output
        time.sleep(3.0)  # 13 frames observed (0.43 s) and a prediction well under way
        assert not injector.received[f"{ns}/{C.TOPIC_PREDICTION}"], "the prediction ended; moot"
        rc = press(p, presses, gap)
    finally:
        injector.pause(ns)
        p.close()
    assert_clean_exit(p, rc, presses)


@pytest.mark.parametrize("presses,gap", [(1, 0.0), (2, 0.05)])
def test_ctrl_c_while_paced_frames_go_out(injector, presses, gap):
    ns, p = _started(injector, "-p", "num_inference_steps:=2", paced=True)
    topic = f"{ns}/{C.TOPIC_PREDICTION}"
    try:
        injector.stream(ns)
        assert wait_for(lambda: injector.received[topic], 120), p.output
        time.sleep(0.2)  # the planner message is out first; the 36 paced frames take 1.2 s
        rc = press(p, presses, gap)
    finally:
        injector.pause(ns)
        p.close()
    assert_clean_exit(p, rc, presses)

"""Start-up faults of the predictor executable: bad parameters, Ctrl-C while the model loads."""

from __future__ import annotations

import signal
import time

import pytest

pytest.importorskip("rclpy")

from harness import NodeProcess, wait_for  # noqa: E402


@pytest.mark.parametrize("arg,named", [
    ("guidance_scale:=-1.0", "guidance_scale out of range"),
    ("num_inference_steps:=many", "num_inference_steps"),
])
def test_bad_start_up_parameters_exit_2_with_one_line(arg, named):
    p = NodeProcess("dtwm_ros.predictor_node", "-p", arg)
    rc = p.wait_exit(60)
    p.close()
    assert rc == 2, p.output
    assert named in p.output and "cannot start" in p.output, p.output
    assert "Traceback" not in p.output, p.output


@pytest.mark.parametrize("presses,gap", [(1, 0.0), (2, 0.05), (2, 0.0), (3, 0.01)])
def test_ctrl_c_during_model_load_exits_at_once(presses, gap):
    p = NodeProcess("dtwm_ros.predictor_node")
    try:
        assert wait_for(lambda: p.saw("dtwm predictor up"), 60), p.output
        time.sleep(0.3)  # the autostart timer has fired: configure is loading the model
        assert not p.saw("model loaded"), "the model loaded before the interrupt; test is moot"
        for _ in range(presses):  # presses close together land anywhere in the teardown
            p.proc.send_signal(signal.SIGINT)
            time.sleep(gap)
        rc = p.wait_exit(30)
    finally:
        p.close()
    # A later press exits 130 at once (dtwm_ros.spin.Interrupts), never by the signal itself.
    assert rc == 0 or (presses > 1 and rc == 130), p.output
    for bad in ("Traceback", "KeyboardInterrupt", "RCLError"):
        assert bad not in p.output, (bad, p.output)
    # it did not wait for the load: the model thread never got to say it had loaded
    assert not p.saw("model loaded"), p.output

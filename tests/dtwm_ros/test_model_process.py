"""``dtwm_ros.model_process``: the predictor in a process of its own. The stand-ins
(``model_process_standins.py``) import no torch, so each model process starts in well under a
second; one test loads the bundled model and compares bytes with the model in-process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from waits import wait_for

from dtwm_ros.model_process import ModelProcessExited, RemoteError, RemotePredictor

HERE = Path(__file__).resolve().parent
STANDIN = "model_process_standins:make"


@pytest.fixture
def standin(monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))  # the model process imports the stand-ins from here
    made: list[RemotePredictor] = []

    def start(**load) -> RemotePredictor:
        made.append(RemotePredictor(load, loader=STANDIN, log=logged.append))
        return made[-1]

    logged: list[str] = []
    start.logged = logged
    yield start
    for rp in made:
        rp.close()


def window(value: int = 7):
    return SimpleNamespace(frames=np.full((13, 6, 8, 3), value, np.uint8))


def gone(pid: int, within: float = 10.0) -> bool:
    end = time.monotonic() + within
    while time.monotonic() < end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        try:
            os.waitpid(pid, os.WNOHANG)  # reap it if it is our child
        except ChildProcessError:
            pass
        time.sleep(0.05)
    return False


def test_a_prediction_and_the_settings_cross_and_the_predictor_s_facts_come_back(standin):
    rp = standin()
    assert (rp.context_frames, rp.publish_hw) == (2, (6, 8))
    assert rp.text.disk_error == "prompt cache: /nowhere is read-only"
    rp.configure(steps=3)
    out = rp.predict(window(9), seed=5)
    assert out.frames.shape == (3, 6, 8, 3) and (out.frames == 9).all() and out.frames.flags.writeable
    assert out.timings["seed"] == 5.0 and out.timings["steps"] == 3.0 and out.world_model == "held"
    assert rp.text.disk_error == "prompt cache: /nowhere is full"  # refreshed by a prediction
    with pytest.raises(ValueError, match="steps must be at least 1"):  # a refusal, as in-process
        rp.configure(steps=0)
    assert rp.predict(window(), seed=1).timings["steps"] == 3.0  # the refused value not kept


def test_the_model_process_starts_with_huge_pages_for_its_blocks(monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))
    monkeypatch.setenv("GLIBC_TUNABLES", "glibc.malloc.arena_max=2")  # a user's own, kept
    with pytest.raises(LookupError) as seen:  # the loader reports what the process was given
        RemotePredictor({"name": "GLIBC_TUNABLES"}, loader="model_process_standins:environment")
    assert str(seen.value) == "GLIBC_TUNABLES=glibc.malloc.arena_max=2:glibc.malloc.hugetlb=1"


@pytest.mark.parametrize("fail, kind, text", [
    ("missing", FileNotFoundError, "/ckpt/model.safetensors"),
    ("custom", RemoteError, "/ckpt/config.json: field 'model' is missing")])
def test_a_load_failure_names_the_file_as_the_model_in_process_would(standin, fail, kind, text):
    with pytest.raises(kind, match=text) as info:
        standin(fail=fail)
    if kind is RemoteError:  # its class lives outside the standard library: named, not imported
        assert info.value.remote_type == "CheckpointProblem"


def test_a_cancel_ends_the_running_prediction_and_the_next_one_runs_whole(standin):
    from dtwm_model.inference.cancel import SamplingCancelled

    rp = standin()
    cancel = threading.Event()
    threading.Timer(0.3, cancel.set).start()
    with pytest.raises(SamplingCancelled):
        rp.predict(window(), seed=0, cancel=cancel, hold=30.0)
    pid = rp.pid
    assert (rp.predict(window(4), seed=0).frames == 4).all() and rp.pid == pid  # the same process


def test_a_killed_model_process_fails_its_prediction_and_a_new_one_takes_over(standin):
    rp = standin()
    rp.configure(steps=4)
    first = rp.pid
    threading.Timer(0.3, os.kill, (first, signal.SIGKILL)).start()
    with pytest.raises(ModelProcessExited, match=f"pid {first}.*killed by signal 9 during predict"):
        rp.predict(window(), seed=0, hold=30.0)
    out = rp.predict(window(3), seed=2)
    assert rp.pid != first and (out.frames == 3).all()
    assert out.timings["steps"] == 4.0  # the last settings, applied again
    assert len(standin.logged) == 1 and f"pid {first}" in standin.logged[0]
    assert f"pid {rp.pid}" in standin.logged[0]


def test_a_model_process_out_of_reach_is_killed_named_and_replaced(standin, monkeypatch):
    import dtwm_ros.model_process as M

    monkeypatch.setattr(M, "CLOSE_WAIT_S", 0.5)  # how long an ended socket waits for an exit
    rp = standin()
    first = rp.pid
    with pytest.raises(ModelProcessExited, match=f"pid {first}.* stopped answering during predict "
                                                 "and was killed"):
        rp.predict(window(), seed=0, hang_up=True)
    assert gone(first, within=2.0)
    assert (rp.predict(window(4), seed=1).frames == 4).all() and rp.pid != first


ENDS = {"returns": "pass", "sys.exit": "sys.exit(0)", "os._exit": "os._exit(0)"}


def test_the_model_process_lets_the_window_go_before_it_waits_for_the_next(monkeypatch):
    """``serve`` in this process (a thread on a socket pair): once it has answered, nothing
    there holds the window it was sent while it waits for the next request."""
    import gc
    import socket
    from multiprocessing.connection import Connection

    from dtwm_ros import model_process as MP

    monkeypatch.syspath_prepend(str(HERE))
    import model_process_standins as standins

    ours, theirs = socket.socketpair()
    cancel_ours, cancel_theirs = socket.socketpair()
    node, model = Connection(ours.detach()), Connection(theirs.detach())
    server = threading.Thread(target=MP.serve, args=(model, MP._CancelFlag(cancel_theirs)),
                              daemon=True)
    server.start()
    try:
        MP.send(node, ("load", STANDIN, {}))
        assert MP.recv(node)[0] == "ok"
        MP.send(node, ("predict", window(), 0, {}))
        kind, value = MP.recv(node)
        assert kind == "ok" and value.frames.shape == (3, 6, 8, 3)
        seen = standins.SEEN[-1]  # serve is now waiting in recv
        assert wait_for(lambda: gc.collect() is not None and seen() is None, 10)
    finally:
        MP.send(node, ("close",))
        server.join(10)
        node.close()
        cancel_ours.close()
        cancel_theirs.close()
    assert not server.is_alive()


def _pair():
    import socket
    from multiprocessing.connection import Connection

    a, b = socket.socketpair()
    return Connection(a.detach()), Connection(b.detach())


def test_arrays_arrive_whole_and_writable_read_straight_into_their_buffers():
    """``send`` / ``recv`` across a socket: the same bytes, writable, and a large array is in
    the receiver once while it arrives (the library's ``recv_bytes_into`` read it into a
    ``BytesIO`` first and copied it: three copies of a window at the peak)."""
    import tracemalloc

    from dtwm_ros.model_process import recv, send

    frames = np.random.default_rng(0).integers(0, 256, (13, 240, 320, 3), dtype=np.uint8)
    a, b = _pair()
    sender = threading.Thread(target=send, args=(a, ("predict", {"frames": frames}, 7)))
    tracemalloc.start()
    try:
        sender.start()
        kind, got, seed = recv(b)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
        sender.join(10)
        a.close()
    assert kind == "predict" and seed == 7 and np.array_equal(got["frames"], frames)
    got["frames"][0, 0, 0] = 1  # writable
    assert peak < 1.2 * frames.nbytes, (peak, frames.nbytes)
    b.close()


def test_a_socket_closed_before_or_during_a_message_is_eof_or_an_error():
    from dtwm_ros.model_process import _recv_bytes_into

    a, b = _pair()
    a.close()
    with pytest.raises(EOFError):
        _recv_bytes_into(b, bytearray(10))
    a, b = _pair()
    a._send(b"\x00\x00\x00\x0aabc")  # 10 bytes announced, 3 sent, then the end
    a.close()
    with pytest.raises(OSError, match="end of file during a message"):
        _recv_bytes_into(b, bytearray(10))


@pytest.mark.parametrize("end", sorted(ENDS))
def test_a_process_that_ends_while_its_model_loads_leaves_no_model_process(end):
    """The node's ways out during a load: the interpreter's exit (``close`` from atexit kills a
    process still loading) and ``os._exit`` on a second Ctrl-C (the parent-death signal)."""
    script = textwrap.dedent(f"""
        import os, sys, threading, time
        sys.path.insert(0, {str(HERE)!r})
        from dtwm_ros.model_process import RemotePredictor
        threading.Thread(target=RemotePredictor, args=({{"sleep": 60.0}}, {STANDIN!r}),
                         daemon=True).start()
        end = time.monotonic() + 20
        kids = []
        while not kids and time.monotonic() < end:
            kids = [p for p in os.listdir("/proc") if p.isdigit() and os.path.exists(f"/proc/{{p}}/stat")
                    and open(f"/proc/{{p}}/stat").read().rsplit(")", 1)[1].split()[1] == str(os.getpid())]
            time.sleep(0.05)
        print(kids[0] if kids else "none", flush=True)
        time.sleep(1.0)  # inside the stand-in's load
        {ENDS[end]}
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    pid = out.stdout.strip()
    assert pid.isdigit(), out.stderr
    assert gone(int(pid)), f"model process {pid} outlived the node ({end})"


def test_the_bundled_model_predicts_the_same_bytes_in_its_own_process():
    """The default way (``model_process`` true) against the model on a thread of this process:
    the same bytes for ``full`` and ``motion``, at one intra-op thread each, though the model
    process has neither torchvision nor scipy mapped and imported the libraries without peft and
    transformers (``lean_imports``; this process may have them)."""
    import torch

    sys.path.insert(0, str(HERE.parent / "model"))
    from pipeline_factory import make_sample

    from dtwm_data.clip_window import window_from_clip
    from dtwm_model.inference.predictor import Predictor

    w = window_from_clip(make_sample(0, hw=(120, 160)))
    rp = RemotePredictor({"path": None, "threads": 1, "lean": True})  # as the node starts it
    try:
        remote = [rp.predict(w, seed=3, out_hw=(144, 192)).frames]
        remote.append(rp.configure(world_model="motion").predict(w, seed=3, out_hw=(144, 192)).frames)
        maps = Path(f"/proc/{rp.pid}/maps").read_text()
    finally:
        rp.close()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        p = Predictor.from_checkpoint(None)
        local = [p.predict(w, generator=torch.Generator().manual_seed(3), out_hw=(144, 192)).frames]
        local.append(p.configure(world_model="motion").predict(w, out_hw=(144, 192)).frames)
    finally:
        torch.set_num_threads(threads)
    assert all(np.array_equal(a, b) for a, b in zip(remote, local))
    assert not np.array_equal(remote[0], remote[1])  # the switch crossed
    assert "/torch/" in maps  # the check below reads the right process
    assert not [line for line in maps.splitlines() if "/torchvision" in line or "/scipy" in line]


def test_the_node_s_process_imports_no_torch_when_the_model_has_its_own():
    """What the node's process imports to build, wire and serve the node; torch would cost it
    about 500 MiB and 10 CPU-s, and its many short ops the interpreter lock."""
    code = ("import sys, rclpy; import dtwm_ros.predictor_node, dtwm_ros.wiring, "
            "dtwm_ros.model_process, dtwm_ros.self_evaluation, dtwm_eval.online; "
            "from dtwm_data.contact_stats import load_release_predictors; "
            "from dtwm_data.slip_warning import load_slip_warning; "
            "from dtwm_model.checkpoint import bundled_checkpoint; "
            "load_release_predictors(bundled_checkpoint()); load_slip_warning(bundled_checkpoint()); "
            "assert 'torch' not in sys.modules, sorted(m for m in sys.modules if 'torch' in m)[:5]")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_the_node_s_loop_predicts_through_a_model_process_and_cleanup_ends_it(standin):
    """``PredictionLoop`` with a model process: the seed crosses as ``seed=``, the result comes
    back through ``on_result``, the snapshot names the process, and ``unload`` (the node's
    cleanup) ends it."""
    from dtwm_ros.prediction_loop import LoopOptions, ModelBundle, PredictionLoop

    results, errors, made = [], [], []

    def load():
        made.append(standin())
        return ModelBundle(made[-1], name="stand-in")

    loop = PredictionLoop(load, LoopOptions(sampler={"steps": 2}, seed=9), results.append,
                          errors.append, log=lambda line: None)
    loop.start_loading()
    assert loop.wait_loaded(30), loop.load_error
    loop.submit(SimpleNamespace(frames=np.full((13, 6, 8, 3), 5, np.uint8),
                                pressure=np.zeros((13, 2, 21, 21), np.float32)))
    end = time.monotonic() + 30
    while not (results or errors) and time.monotonic() < end:
        time.sleep(0.02)
    assert results and not errors, errors
    assert (results[0].frames == 5).all() and results[0].world_model == "held"
    assert (results[0].timings["seed"], results[0].timings["steps"]) == (9.0, 2.0)
    pid = made[0].pid
    assert loop.snapshot()["model_pid"] == pid
    loop.unload()
    assert gone(pid) and loop.snapshot()["model_pid"] is None

"""benchmarks/node_memory.py's breakdown helpers (the benchmark itself runs the node; its
figures are committed under docs/results/node_memory/, not asserted here)."""

from __future__ import annotations

import tracemalloc

import numpy as np

from benchmarks import node_memory as bench


def test_traced_allocations_are_grouped_by_the_source_that_holds_them():
    tracemalloc.start(4)
    try:
        held = np.ones(2**18, np.uint8)  # 256 KiB allocated from this test file: "other"
        by = bench.traced_by_category(tracemalloc.take_snapshot())
    finally:
        tracemalloc.stop()
    assert set(by) == {name for name, _ in bench.CATEGORIES} | {"other"}
    assert by["other"] >= 0.25 and held.sum() == held.size


def test_frames_decoded_in_an_input_callback_are_the_inputs_not_publishing():
    # the camera callback's decode, innermost first: allocated in image.py, held by the window
    decoded = ["/x/msg_adapters/image.py", "/x/dtwm_ros/wiring.py", "/x/rclpy/executors.py"]
    assert bench.category(decoded).startswith("inputs decoded")
    published = ["/x/msg_adapters/image.py", "/x/dtwm_ros/outputs.py"]  # a published frame
    assert bench.category(published) == "publishing / message copies"
    assert bench.category(["/x/dtwm_ros/wiring.py", "/x/dtwm_ros/self_evaluation.py"]) == \
        "self-evaluation"  # the callback's reduction for the self-evaluation is its
    assert bench.category(["/usr/lib/python3.11/json/decoder.py"]) == "other"


def test_glibc_heap_figures_and_tensor_bytes():
    info = bench.mallinfo()
    assert info is None or info["heap_in_use"] > 0
    import torch

    assert bench.tensor_mib(torch.nn.Linear(1024, 256)) == (1024 * 256 + 256) * 4 / 2**20
    assert bench.tensor_mib(None) == 0.0


def test_allocator_tuning_applies_on_glibc():
    import ctypes

    import pytest

    from dtwm_ros.allocator import tune_allocator

    try:
        ctypes.CDLL("libc.so.6")
    except OSError:
        pytest.skip("not glibc")
    assert tune_allocator() is True  # every mallopt call accepted


SMAPS = """\
55d0c0000000-55d0c4000000 rw-p 00000000 00:00 0                          [heap]
Rss:               65536 kB
Private_Dirty:     65536 kB
7f0000000000-7f0000100000 r-xp 00000000 08:01 1234  /venv/lib/python3.11/site-packages/torch/lib/libtorch_cpu.so
Rss:                1024 kB
Private_Dirty:         0 kB
7f0000100000-7f0000200000 rw-p 00100000 08:01 1234  /venv/lib/python3.11/site-packages/torch/lib/libtorch_cpu.so
Private_Dirty:      1024 kB
7f0000200000-7f0000600000 rw-p 00000000 00:00 0
Private_Dirty:      4096 kB
7f0000600000-7f0000700000 rw-p 00000000 08:01 99                         /usr/lib/libc.so.6
Private_Dirty:       512 kB
7ffc00000000-7ffc00100000 rw-p 00000000 00:00 0                          [stack]
Private_Dirty:       256 kB
"""


def test_private_memory_is_grouped_by_mapping():
    assert bench.private_by_mapping(SMAPS) == {"[heap]": 64.0, "[anon]": 4.0, "torch": 1.0,
                                               "libc.so.6": 0.5, "[stack]": 0.2, "rest": 0.0}
    top2 = bench.private_by_mapping(SMAPS, top=2)
    assert top2 == {"[heap]": 64.0, "[anon]": 4.0, "rest": 1.8}


def test_rollup_figures_of_this_process():
    m = bench.memory_mib()
    assert set(m) == set(bench.ROLLUP_FIELDS)
    assert 0 < m["Private_Dirty"] <= m["Rss"] and m["Pss"] <= m["Rss"]


def test_each_way_runs_in_a_child_with_its_own_way_and_summary_file(tmp_path):
    args = bench.child_args(["--replay-s", "5", "--way", "both", "--out=x", "--json", "y"],
                            "main", tmp_path / "s.json")
    assert args == ["--replay-s", "5", "--way", "main", "--json", str(tmp_path / "s.json")]
    assert bench.WAYS["main"][0] == {bench.FULL_IMPORTS_ENV: "1"}
    assert [s[0] for s in bench.IMPORT_STEPS["new"]][-1] == bench.MODEL_IMPORT[0]


def test_side_by_side_sums_each_way_s_processes_and_leaves_a_phase_it_lacks_blank():
    """The model-process way has no ``libraries`` phase in the node's process (the model's
    libraries load in the model process): its row reads nan, the others are the sums."""
    def way(rss, pss, private, phases):
        return {"rss_mib": dict(zip(phases, rss)), "pss_mib": dict(zip(phases, pss)),
                "private_dirty_mib": dict(zip(phases, private)), "flood": {"growth": 1.0, "peak": 2.0},
                "predictions_total": 3}
    text = bench.side_by_side({
        "new": way([70, 800, 900], [69, 790, 880], [30, 450, 590], ("import", "libraries", "replay")),
        "process": way([73, 972], [72, 935], [34, 600], ("import", "replay"))})
    rows = {line.split()[0]: line.split()[1:] for line in text.splitlines()[2:8]}
    assert rows["libraries"] == ["800.0", "nan", "790.0", "nan", "450.0", "nan"]
    assert rows["replay"] == ["900.0", "972.0", "880.0", "935.0", "590.0", "600.0"]
    assert "process: after replay 972 MiB (target < 900: NOT MET)" in text


def test_spread_sums_the_two_processes_and_keeps_each_one_s_own():
    """A swing of the summed readings can be told to the process that made it."""
    s = bench.spread([(140.0, 700.0), (150.0, 860.0), (145.0, 705.0)])
    assert (s["min"], s["median"], s["max"], s["samples"]) == (840.0, 850.0, 1010.0, 3)
    assert s["node"] == {"min": 140.0, "median": 145.0, "max": 150.0}
    assert s["model"] == {"min": 700.0, "median": 705.0, "max": 860.0}
    lines = bench._by_process("the replay's second half", s)
    assert lines == ["  the node's process in the replay's second half: min / median / max 140 / 145 / 150 MiB",
                     "  the model process in the replay's second half: min / median / max 700 / 705 / 860 MiB"]
    assert bench._by_process("the flood's second half", {}) == []


def test_settle_waits_for_a_quiet_spell_and_gives_up_at_its_timeout():
    """A phase is read once the prediction loop has been idle ``quiet_s`` in a row: a loop busy
    for its first 0.2 s, then idle, settles after about 0.2 + quiet_s; one busy for good returns
    at the timeout."""
    import time

    class Loop:
        def __init__(self, busy_for):
            self.until = time.monotonic() + busy_for

        @property
        def busy(self):
            return time.monotonic() < self.until

    waited = bench.settle(Loop(0.2), quiet_s=0.3, timeout=5.0, step=0.01)
    assert 0.45 <= waited < 1.5
    assert 0.4 <= bench.settle(Loop(60.0), quiet_s=0.1, timeout=0.4, step=0.01) < 1.0

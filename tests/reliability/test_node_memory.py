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


def test_glibc_heap_figures_and_tensor_bytes():
    info = bench.mallinfo()
    assert info is None or info["heap_in_use"] > 0
    import torch

    assert bench.tensor_mib(torch.nn.Linear(1024, 256)) == (1024 * 256 + 256) * 4 / 2**20
    assert bench.tensor_mib(None) == 0.0


def test_allocator_tuning_applies_on_glibc():
    import ctypes

    import pytest

    from dtwm_ros.prediction_loop import tune_allocator

    try:
        ctypes.CDLL("libc.so.6")
    except OSError:
        pytest.skip("not glibc")
    assert tune_allocator() is True  # every mallopt call accepted


def test_smaps_breakdown_adds_up_and_names_the_largest_mappings():
    import os

    import pytest

    if not os.path.exists("/proc/self/smaps"):
        pytest.skip("Linux /proc only")
    s = bench.smaps_breakdown(top=3)
    assert 0 < s["Pss"] <= s["Rss"] and s["Private_Dirty"] <= s["Rss"]
    assert 0 <= s["gpu_libraries"] <= s["Rss"] and len(s["largest"]) == 3
    assert abs(bench.rss_mib() - s["Rss"]) < 0.2 * s["Rss"]

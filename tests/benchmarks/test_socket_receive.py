"""benchmarks/socket_receive.py: both ways receive the same bytes, and the library's holds a
second copy of the message while the model process's does not."""

from __future__ import annotations

import numpy as np

from benchmarks import socket_receive as B


def test_the_library_way_holds_a_copy_and_the_direct_way_none():
    frames = np.random.default_rng(1).integers(0, 256, (4, 120, 160, 3), dtype=np.uint8)
    payload = memoryview(frames).cast("B")
    mib = frames.nbytes / 2**20
    _, library = B.receive_once(B.WAYS["library recv_bytes_into"], payload)
    _, direct = B.receive_once(B.WAYS["model_process._recv_bytes_into"], payload)
    assert library > 0.9 * mib and direct < 0.1 * mib, (library, direct, mib)


def test_the_benchmark_prints_both_ways(capsys):
    assert B.main(["--rounds", "1", "--frames", "2", "--hw", "48", "64"]) == 0
    out = capsys.readouterr().out
    assert "library recv_bytes_into: receive median" in out
    assert "model_process._recv_bytes_into: receive median" in out

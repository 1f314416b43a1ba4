"""Receiving a window from the node in the model process: the library's way against the one
``dtwm_ros.model_process.recv`` uses, alternating, in one run.

    python benchmarks/socket_receive.py            # 13 frames at 480x640, 20 rounds
    python benchmarks/socket_receive.py --rounds 3 # smoke

A thread sends one window's frames (``Connection.send_bytes``) over a socket pair and this thread
receives them into a preallocated buffer, either with ``Connection.recv_bytes_into`` (which reads
into a growing ``io.BytesIO`` and copies it into the buffer) or with ``_recv_bytes_into`` (which
reads from the socket into the buffer itself). It prints, for each, the median receive time and
the median peak of memory ``tracemalloc`` saw allocated during the receive, besides the buffer.
"""

from __future__ import annotations

import argparse
import socket
import threading
import time
import tracemalloc
from multiprocessing.connection import Connection

import numpy as np

from dtwm_ros.model_process import _recv_bytes_into

WAYS = {"library recv_bytes_into": lambda conn, buf: conn.recv_bytes_into(buf),
        "model_process._recv_bytes_into": _recv_bytes_into}


def _pair() -> tuple[Connection, Connection]:
    a, b = socket.socketpair()
    return Connection(a.detach()), Connection(b.detach())


def receive_once(receive, payload: memoryview) -> tuple[float, float]:
    """(milliseconds, peak MiB traced during the receive) of one receive of ``payload``."""
    a, b = _pair()
    buf = bytearray(len(payload))
    sender = threading.Thread(target=a.send_bytes, args=(payload,))
    tracemalloc.start()
    try:
        t0 = time.perf_counter()
        sender.start()
        receive(b, buf)
        ms = (time.perf_counter() - t0) * 1e3
        peak = tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()
        sender.join(30)
        a.close()
        b.close()
    if buf != payload:
        raise AssertionError("the bytes received differ from those sent")
    return ms, peak


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=20, help="receives of each way (alternating)")
    ap.add_argument("--frames", type=int, default=13)
    ap.add_argument("--hw", type=int, nargs=2, default=(480, 640))
    args = ap.parse_args(argv)
    frames = np.random.default_rng(0).integers(0, 256, (args.frames, *args.hw, 3), dtype=np.uint8)
    payload = memoryview(frames).cast("B")
    got: dict[str, list[tuple[float, float]]] = {name: [] for name in WAYS}
    for _ in range(args.rounds):
        for name, receive in WAYS.items():
            got[name].append(receive_once(receive, payload))
    print(f"{args.frames} frames at {args.hw[0]}x{args.hw[1]}: {frames.nbytes / 2**20:.1f} MiB, "
          f"{args.rounds} rounds each, alternating")
    for name, rows in got.items():
        v = np.array(rows)
        print(f"  {name}: receive median {np.median(v[:, 0]):.1f} ms (IQR "
              f"{np.percentile(v[:, 0], 25):.1f}-{np.percentile(v[:, 0], 75):.1f}), peak allocated "
              f"besides the buffer median {np.median(v[:, 1]):.1f} MiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

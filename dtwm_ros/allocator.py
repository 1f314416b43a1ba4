"""glibc's malloc for the long-running processes: the node's (``predictor_node.main``) and its
model process's (``model_process.main``), set before their threads start, and the freed memory
given back after an unload."""

from __future__ import annotations

import ctypes
import sys

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD, M_ARENA_MAX = -1, -3, -8  # glibc's mallopt parameters
MMAP_THRESHOLD = 256 * 1024
"""Allocations from this size up are mmapped, and unmapped when freed (camera frames are 0.9 MB)."""
ARENA_MAX = 2
"""Heap arenas: glibc's default, 8 per core, lets every thread fragment its own."""


def tune_allocator(mmap_threshold: int = MMAP_THRESHOLD) -> bool:
    """Set glibc's malloc for a long-running node or its model process, before their threads
    start; True when set.

    Fixing the mmap threshold stops glibc's adaptive one from climbing (it rises to 32 MB once
    a large mmapped block is freed), after which every camera frame and decoded tensor lands in
    the heap and freed frames stay resident between the chunks still in use; fewer arenas
    leave fewer half-empty heaps. ``benchmarks/node_memory.py`` measures the result. The price
    is page faults: every large tensor of a prediction is mapped afresh (85k faults per
    prediction of the bundled model against 12k with the adaptive threshold; 158k a second in
    a node under a 30 Hz replay). Measured the other way, the adaptive threshold held 1208 MiB
    after the 60 s replay against 927, and a fixed 8 MiB one 1130: memory wins. In the model
    process a fixed 8 MiB threshold made one prediction 295 ms instead of 461 (standalone, 62.7k
    page faults against 8.0k), but a 25-minute soak with it grew +3.07 MiB/min after warm-up and
    was no faster (p90 1314 ms against 744 at 256 KiB, in another hour): not applied."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return False  # not glibc
    ok = libc.mallopt(M_MMAP_THRESHOLD, mmap_threshold) == 1
    ok &= libc.mallopt(M_TRIM_THRESHOLD, 2 * mmap_threshold) == 1
    return bool(ok & (libc.mallopt(M_ARENA_MAX, ARENA_MAX) == 1))


def release_memory() -> None:
    """Give freed memory back: glibc keeps freed heap pages mapped, and torch caches CUDA blocks."""
    torch = sys.modules.get("torch")  # not imported for this: the model may live elsewhere
    if torch is not None and torch.cuda.is_available():
        torch.cuda.empty_cache()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass  # not glibc: the allocator keeps its pages, RSS stays higher

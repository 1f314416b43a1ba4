"""glibc's malloc for the long-running processes: the node's (``predictor_node.main``) and its
model process's (``model_process.main``), set before their threads start, transparent huge pages
for the model process's large blocks (``model_process_env``), and the freed memory given back
after an unload."""

from __future__ import annotations

import ctypes
import sys

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD, M_ARENA_MAX = -1, -3, -8  # glibc's mallopt parameters
MMAP_THRESHOLD = 256 * 1024
"""Allocations from this size up are mmapped, and unmapped when freed (camera frames are 0.9 MB)."""
ARENA_MAX = 2
"""Heap arenas: glibc's default, 8 per core, lets every thread fragment its own."""
TUNABLES_ENV = "GLIBC_TUNABLES"
HUGEPAGES = "glibc.malloc.hugetlb"
"""glibc's tunable (2.35+): 1 madvises its mmapped blocks for transparent huge pages."""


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


def model_process_env(env: dict[str, str]) -> dict[str, str]:
    """``env`` for the model process, with ``glibc.malloc.hugetlb=1`` added to
    ``GLIBC_TUNABLES`` unless it already sets that tunable (``=0`` switches it off).

    Why: with the fixed mmap threshold every tensor of 256 KiB or more is mapped afresh, so a
    prediction of the bundled model takes ~65k page faults, and they are most of its time.
    Huge pages (where the kernel allows them: ``transparent_hugepage`` ``always`` or
    ``madvise``; with ``never`` the tunable does nothing) fault 2 MiB at a time. Measured by
    ``benchmarks/model_allocator.py`` (session 27, alternating, one torch thread): 325 -> 231
    ms a prediction, 1.43x [1.30, 1.71], 66.7k -> 34.5k faults, RSS 704 -> 708 MiB; glibc's
    adaptive threshold was 141 ms at 742 MiB, and grows (see ``tune_allocator``). The blocks
    are still unmapped when freed, so memory does not grow: a 30-minute soak's model process
    -0.06 MiB/min. glibc reads its tunables when a process starts, so this is set for the
    model process the node starts, not for the node's own process."""
    tunables = [t for t in env.get(TUNABLES_ENV, "").split(":") if t]
    if not any(t.partition("=")[0] == HUGEPAGES for t in tunables):
        tunables.append(f"{HUGEPAGES}=1")
    return {**env, TUNABLES_ENV: ":".join(tunables)}


def release_memory() -> None:
    """Give freed memory back: glibc keeps freed heap pages mapped, and torch caches CUDA blocks."""
    torch = sys.modules.get("torch")  # not imported for this: the model may live elsewhere
    if torch is not None and torch.cuda.is_available():
        torch.cuda.empty_cache()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass  # not glibc: the allocator keeps its pages, RSS stays higher

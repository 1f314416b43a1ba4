"""Drop library pages a CPU node does not need from its resident set (issue #29).

torch is the CUDA build (pinned), so ``import torch`` maps libtorch_cuda, cuBLASLt, nvJitLink,
NVRTC, triton ... and the dynamic loader and their static initialisers touch about 240 MiB of
them, which then count in the node's resident size although a CPU node never runs that code.
Those pages are clean copies of the library files (nothing was written to them), so telling the
kernel we no longer need them (``madvise(MADV_DONTNEED)``) only unmaps them from this process:
should any of them be used later they fault back in from the file, unchanged. Mappings that are
writable or hold any private (copy-on-write) page, such as relocated data, are never touched,
since dropping those would lose what was written. This is exactly what the kernel itself does
to clean file pages under memory pressure, done once, early, so the node's resident size is its
working set rather than everything its imports touched.

``DTWM_LIBRARY_PAGES`` picks what is dropped: ``gpu`` (the GPU libraries only: their pages never
come back on a CPU node), ``all`` (every library's clean pages, also those the imports touched
once -- static initialisers, import-time code; the pages prediction uses fault back in from the
page cache during the first predictions) or ``keep`` (nothing: the node as before, the
benchmark's baseline). ``benchmarks/node_memory.py --compare`` measures each.
"""

from __future__ import annotations

import ctypes
import os
import re

MODE_ENV = "DTWM_LIBRARY_PAGES"
MODES = ("keep", "gpu", "all")
DEFAULT_MODE = "all"
GPU_LIBRARY = re.compile(r"^lib(cu|nv|torch_cuda|c10_cuda|triton|caffe2_nvrtc)")
"""File names of the GPU-only libraries (CUDA runtime and maths, NVRTC, torch's CUDA parts,
triton's compiler); CPU libraries (libtorch_cpu, oneDNN inside it, libgomp) are not matched."""
MADV_DONTNEED = 4
_MAPPING = re.compile(r"^([0-9a-f]+)-([0-9a-f]+) (\S+) \S+ \S+ \S+\s*(.*)$")


def read_mappings(smaps: str = "/proc/self/smaps") -> list[dict]:
    """Every mapping of ``smaps``: lo, hi, perms, path and its kB fields (Rss, Anonymous ...)."""
    maps: list[dict] = []
    with open(smaps) as f:
        for line in f:
            m = _MAPPING.match(line)
            if m:
                maps.append({"lo": int(m[1], 16), "hi": int(m[2], 16), "perms": m[3],
                             "path": m[4].strip()})
            elif maps and line.endswith("kB\n"):
                key, value = line.split(":", 1)
                maps[-1][key] = int(value.split()[0])
    return maps


def droppable(m: dict, mode: str = "gpu") -> bool:
    """A read-only file mapping whose resident pages are all clean file pages (of a GPU
    library, unless ``mode`` is "all")."""
    # /dev mappings (drivers' memory) are not file copies: never dropped
    return (m["path"].startswith("/") and not m["path"].startswith("/dev/")
            and "w" not in m["perms"] and m.get("Rss", 0) > 0
            and m.get("Anonymous", 1) == 0 and m.get("Private_Dirty", 1) == 0
            and m.get("Shared_Dirty", 1) == 0
            and (mode == "all" or bool(GPU_LIBRARY.match(os.path.basename(m["path"])))))


def library_pages_mode() -> str:
    """``DTWM_LIBRARY_PAGES`` (default ``DEFAULT_MODE``); an unknown value is a ValueError."""
    mode = os.environ.get(MODE_ENV, "") or DEFAULT_MODE
    if mode not in MODES:
        raise ValueError(f"{MODE_ENV}={mode!r}: expected one of {', '.join(MODES)}")
    return mode


def release_library_pages(mode: str | None = None) -> float:
    """Unmap the clean resident library pages ``mode`` names (default: ``library_pages_mode``);
    the MiB released (0 for "keep", or where not Linux / glibc). Call only in a process that
    will not use the GPU: nothing breaks otherwise, but the pages come back."""
    mode = library_pages_mode() if mode is None else mode
    if mode == "keep":
        return 0.0
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        maps = read_mappings()
    except OSError:
        return 0.0
    libc.madvise.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    released = 0
    for m in (m for m in maps if droppable(m, mode)):
        if libc.madvise(m["lo"], m["hi"] - m["lo"], MADV_DONTNEED) == 0:
            released += m["Rss"]
    return released / 1024

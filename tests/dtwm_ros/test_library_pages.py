"""dtwm_ros.library_pages: only clean GPU-library pages are dropped, and torch computes the same
after (the memory it saves is measured by benchmarks/node_memory.py, not here)."""

from __future__ import annotations

import os

import pytest

from dtwm_ros import library_pages as L

CLEAN = {"lo": 0x1000, "hi": 0x3000, "perms": "r-xp", "path": "/venv/nvidia/libcublasLt.so.13",
         "Rss": 8, "Anonymous": 0, "Private_Dirty": 0, "Shared_Dirty": 0}


def test_only_read_only_clean_library_mappings_are_droppable():
    assert L.droppable(CLEAN)
    assert L.droppable({**CLEAN, "path": "/venv/torch/lib/libtorch_cuda.so"})
    assert not L.droppable({**CLEAN, "perms": "rw-p"})            # writable: data
    assert not L.droppable({**CLEAN, "Anonymous": 4})             # relocated (copy-on-write)
    assert not L.droppable({**CLEAN, "Private_Dirty": 4})
    assert not L.droppable({**CLEAN, "Rss": 0})                   # nothing resident
    assert not L.droppable({**CLEAN, "path": "/venv/torch/lib/libtorch_cpu.so"})
    assert not L.droppable({**CLEAN, "path": "[heap]"})
    assert not L.droppable({**CLEAN, "path": "/dev/nvidia0"}, "all")  # a driver's memory
    assert not L.droppable({k: v for k, v in CLEAN.items() if k != "Anonymous"})  # unknown
    cpu = {**CLEAN, "path": "/venv/torch/lib/libtorch_cpu.so"}
    assert L.droppable(cpu, "all") and not L.droppable({**cpu, "perms": "rw-p"}, "all")
    assert not L.droppable({**cpu, "Anonymous": 4}, "all")


def test_smaps_is_read_into_mappings_with_their_kb_fields(tmp_path):
    smaps = tmp_path / "smaps"
    smaps.write_text(
        "7f0000000000-7f0000002000 r-xp 00000000 08:01 123    /lib/libnvrtc.so.13\n"
        "Size:                  8 kB\nRss:                   4 kB\nAnonymous:             0 kB\n"
        "VmFlags: rd ex mr mw me\n"
        "7f0000002000-7f0000003000 rw-p 00000000 00:00 0\n"
        "Rss:                   4 kB\nAnonymous:             4 kB\n")
    a, b = L.read_mappings(str(smaps))
    assert (a["lo"], a["hi"], a["perms"], a["path"], a["Rss"]) == (
        0x7F0000000000, 0x7F0000002000, "r-xp", "/lib/libnvrtc.so.13", 4)
    assert b["path"] == "" and b["Anonymous"] == 4 and "VmFlags" not in a


@pytest.mark.skipif(not os.path.exists("/proc/self/smaps"), reason="Linux /proc only")
@pytest.mark.parametrize("mode", ["gpu", "all"])
def test_torch_computes_the_same_after_library_pages_are_released(mode):
    import torch

    def compute():
        g = torch.Generator().manual_seed(0)
        x, w = torch.randn(2, 3, 16, 16, generator=g), torch.randn(4, 3, 3, 3, generator=g)
        return torch.nn.functional.conv2d(x, w) @ torch.randn(14, 5, generator=g)

    before = compute()
    assert L.release_library_pages(mode) >= 0.0
    assert torch.equal(before, compute())  # the pages it needed faulted back in, unchanged
    if mode == "gpu":  # a CPU computation brings (almost) none of the GPU libraries back
        assert sum(m["Rss"] for m in L.read_mappings() if L.droppable(m)) / 1024 <= 2.0


def test_the_mode_comes_from_the_environment_and_keep_releases_nothing(monkeypatch):
    monkeypatch.setenv(L.MODE_ENV, "keep")
    assert L.library_pages_mode() == "keep" and L.release_library_pages() == 0.0
    monkeypatch.delenv(L.MODE_ENV)
    assert L.library_pages_mode() == L.DEFAULT_MODE
    monkeypatch.setenv(L.MODE_ENV, "some")
    with pytest.raises(ValueError, match="DTWM_LIBRARY_PAGES='some'"):
        L.library_pages_mode()

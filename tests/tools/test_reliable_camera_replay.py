"""tools/reliable_camera_replay.py's counter: frames missing between consecutive stamps, by
minute, with a loop pass's jump back not counted."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("reliable_camera_replay",
                                               ROOT / "tools" / "reliable_camera_replay.py")
tool = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tool)


def _msg(t: float):
    sec = int(t)
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(
        sec=sec, nanosec=int(round((t - sec) * 1e9)))))


def test_missing_frames_are_counted_by_minute_and_a_jump_back_is_not(monkeypatch):
    clock = [1000.0]
    monkeypatch.setattr(tool.time, "monotonic", lambda: clock[0])
    count = tool._Counter(30.0)
    for i in [0, 1, 2, 5, 6]:  # frames 3 and 4 lost in the first minute
        count(_msg(50.0 + i / 30))
    clock[0] += 90.0  # the second minute: a loop pass, then frame 2 lost
    for i in [0, 1, 3]:
        count(_msg(10.0 + i / 30))
    assert count.received == 8 and count.missed == {0: 2, 1: 1}

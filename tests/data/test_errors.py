"""The errors about a named subject: one message format, and they survive pickling (a worker
process's error reaches the parent as the same error with the same attributes)."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from dtwm_bags.reader import BagError
from dtwm_data.clips import ClipError
from dtwm_data.episode import EpisodeError
from dtwm_data.errors import SubjectError
from dtwm_msg_adapters.types import MessageError

CASES = [
    (EpisodeError("/c/Home/t/ep", "pressure_grids.npz", "bad shape", field="left_pressure_grid"),
     "episode /c/Home/t/ep: pressure_grids.npz field 'left_pressure_grid': bad shape",
     {"episode": Path("/c/Home/t/ep"), "file": "pressure_grids.npz", "field": "left_pressure_grid"},
     Exception),
    (EpisodeError("/c/Home/t/ep", "chest.mp4", "no frames"), "episode /c/Home/t/ep: chest.mp4: no frames",
     {"field": None}, Exception),
    (ClipError("Home/t/ep/003", Path("/cache/x.npz"), "file is missing"),
     "clip Home/t/ep/003: /cache/x.npz: file is missing", {"clip": "Home/t/ep/003", "file": "/cache/x.npz"},
     Exception),
    (BagError("runs/ep.mcap", "no camera topic"), "runs/ep.mcap: no camera topic",
     {"bag": Path("runs/ep.mcap")}, RuntimeError),
    (MessageError("Image.step", "too small"), "Image.step: too small", {"field": "Image.step"}, ValueError),
]


@pytest.mark.parametrize("err, text, attrs, builtin", CASES, ids=lambda c: type(c).__name__)
def test_subject_errors_name_their_subject_and_pickle_whole(err, text, attrs, builtin):
    back = pickle.loads(pickle.dumps(err))
    for e in (err, back):
        assert type(e) is type(err) and isinstance(e, (SubjectError, builtin))
        assert str(e) == text and e.args == (text,)
        assert e.reason == text.rsplit(": ", 1)[1]
        assert {k: getattr(e, k) for k in attrs} == attrs

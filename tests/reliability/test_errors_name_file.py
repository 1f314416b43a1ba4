"""Issue #29 item 3: `dtwm clips` names the file a refusal comes from, as well as the episode
(the episode reader and `dtwm bag`: tests/data/test_episode.py, tests/bags/test_convert.py)."""

from __future__ import annotations

from pathlib import Path

import cv2
import pytest

from dtwm_data import clips as C
from dtwm_data import keys


@pytest.fixture(scope="module")
def episode(tmp_path_factory) -> Path:
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    root = tmp_path_factory.mktemp("clip_errors")
    (ep,) = synthesize_corpus(root / "egotouch", config=SynthConfig(episodes=1, seed=3,
                                                                     frames=(49, 49)))
    return Path(ep)


@pytest.mark.parametrize("target,error,file", [
    ("_resize", cv2.error("resize: bad frame"), keys.CHEST_VIDEO),
    ("clip_arrays", ValueError("joints: bad shape"), keys.PRESSURE_GRIDS),
])
def test_a_clip_that_cannot_be_cut_names_the_episode_and_the_file(episode, tmp_path, monkeypatch,
                                                                  target, error, file):
    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(C, target, fail)
    outcome = C.process_episode(episode, tmp_path / "clips", C.ClipConfig(), overwrite=True)
    assert outcome.record is None
    assert outcome.error.startswith(f"episode {episode}: {file}: "), outcome.error
    assert str(error) in outcome.error
    assert not any((tmp_path / "clips").rglob("*.partial*"))  # nothing half-written left

"""The default recipe fits the motion layer (and its vision-only twin) whatever the preset's anchor:
first for a motion-anchored transformer, after training for one anchored on frame K."""

from __future__ import annotations

import json
import types

import pytest

from dtwm_model.training import build, train_default


class _FakeTrainer:
    """What ``train_default`` reads of a ``Trainer``; records when it trained."""

    def __init__(self, events: list[str]):
        self.events = events
        self.tc = types.SimpleNamespace(max_steps=3)
        self.clip_ids = ["a", "b"]
        self.last_check = None
        self.cfg = types.SimpleNamespace(sampler=types.SimpleNamespace(num_inference_steps=1))

    def pre_encode(self, progress):
        self.events.append("pre_encode")

    def train(self, progress, max_seconds, checkpoint_every_s):
        self.events.append("train")
        return types.SimpleNamespace(step=3, seconds=0.1, losses=[0.5, 0.25])


@pytest.mark.parametrize("anchor, order", [("held", ["pre_encode", "train", "motion"]),
                                           ("motion", ["motion", "pre_encode", "train"])])
def test_the_motion_layer_is_fitted_once_in_the_anchors_order(tmp_path, monkeypatch, anchor, order):
    events: list[str] = []
    seen_options = []
    monkeypatch.setattr(train_default, "prepare_clips", lambda work, *a: work / "clips")
    monkeypatch.setattr(train_default, "heldout_clips", lambda work, *a: work / "heldout_clips")
    monkeypatch.setattr(train_default, "_preset_anchor", lambda: anchor)
    monkeypatch.setattr(train_default, "copy_release_predictors", lambda clips, out: [])
    monkeypatch.setattr(train_default, "_versions", lambda: {})

    def fake_motion(args, work, clips):
        events.append("motion")
        return {"hands": {"steps": 1}, "vision_twin": {"hands": {"steps": 1}}}

    def fake_build(options):
        seen_options.append(options)
        return _FakeTrainer(events)

    monkeypatch.setattr(train_default, "add_motion_layer", fake_motion)
    monkeypatch.setattr(build, "build_trainer", fake_build)
    out = tmp_path / "out"
    args = train_default.parse_args(["--out", str(out), "--work", str(tmp_path / "work"), "--steps", "3",
                                     "--max-minutes", "0", "--no-progress"])
    args.max_minutes = None
    train_default.train_default(args)
    assert events == order
    # the motion-anchored transformer trains on top of the layer just written into --out
    assert seen_options[0].motion == (out if anchor == "motion" else None)
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["motion_layer"]["vision_twin"]["hands"]["steps"] == 1


def test_no_motion_layer_when_asked_for_none(tmp_path, monkeypatch):
    events: list[str] = []
    monkeypatch.setattr(train_default, "prepare_clips", lambda work, *a: work / "clips")
    monkeypatch.setattr(train_default, "copy_release_predictors", lambda clips, out: [])
    monkeypatch.setattr(train_default, "_versions", lambda: {})
    monkeypatch.setattr(train_default, "add_motion_layer", lambda *a: events.append("motion"))
    monkeypatch.setattr(build, "build_trainer", lambda options: _FakeTrainer(events))
    args = train_default.parse_args(["--out", str(tmp_path / "out"), "--work", str(tmp_path / "w"),
                                     "--motion-episodes", "0", "--heldout-clips", "0", "--no-progress"])
    args.max_minutes = None
    train_default.train_default(args)
    assert events == ["pre_encode", "train"]
    assert json.loads((tmp_path / "out" / "provenance.json").read_text())["motion_layer"] is None

"""``dtwm train-motion`` end to end at a small size: a checkpoint gains a motion layer."""

from __future__ import annotations

import json
import shutil

import pytest
import torch

from dtwm_model.checkpoint import bundled_checkpoint
from dtwm_model.commands import train_motion


@pytest.mark.slow
def test_train_motion_adds_a_layer_the_predictor_loads(tmp_path):
    from dtwm_data.clips import build_clip_cache
    from dtwm_data.synth import SynthConfig, synthesize_corpus
    from dtwm_model.inference.predictor import Predictor

    ckpt = tmp_path / "ckpt"
    shutil.copytree(bundled_checkpoint(), ckpt, ignore=shutil.ignore_patterns("motion.*"))
    synthesize_corpus(tmp_path / "corpus", config=SynthConfig(episodes=2, seed=9, frames=(110, 110)))
    build_clip_cache(tmp_path / "corpus", tmp_path / "clips")
    assert train_motion.main(["--checkpoint", str(ckpt), "--synthetic", "4", "--clips",
                              str(tmp_path / "clips"), "--steps", "20", "--camera-context", "36"]) == 0
    doc = json.loads((ckpt / "motion.json").read_text())
    assert doc["figures"]["corpus"].startswith("synthetic, 4 video-free episodes")
    assert doc["figures"]["hands"]["train_windows"] > 0
    predictor = Predictor.from_checkpoint(ckpt)
    assert predictor.use_motion and predictor.context_frames == doc["config"]["camera_context"] > 0
    assert set(doc["figures"]["camera"]) == {"12", str(12 + doc["config"]["camera_context"])}
    twin = predictor.vision_layer  # fitted beside it: what tactile_scale=0 predicts with
    assert twin is not None and not twin.cfg.touch and twin.num_features < predictor.motion_layer.num_features
    assert torch.equal(twin.camera.weight, predictor.motion_layer.camera.weight)  # the camera is shared
    assert predictor.configure(tactile_scale=0.0).active_motion_layer is twin
    (ckpt / "motion_vision.safetensors").unlink()
    with pytest.raises(ValueError, match="vision-only twin"):
        Predictor.from_checkpoint(ckpt, tactile_scale=0.0)
    assert train_motion.main(["--checkpoint", str(ckpt), "--synthetic", "3", "--steps", "10",
                              "--vision-twin-only"]) == 0
    assert Predictor.from_checkpoint(ckpt, tactile_scale=0.0).vision_layer is not None

    hands = predictor.motion_layer.hands.state_dict()
    assert train_motion.main(["--checkpoint", str(ckpt), "--clips", str(tmp_path / "clips"),
                              "--camera-only", "--camera-context", "0"]) == 0
    refit = Predictor.from_checkpoint(ckpt)
    assert refit.context_frames == 0 and list(json.loads((ckpt / "motion.json").read_text())
                                              ["figures"]["camera"]) == ["12"]
    assert all(torch.equal(v, refit.motion_layer.hands.state_dict()[k]) for k, v in hands.items())
    bare = tmp_path / "bare"
    shutil.copytree(bundled_checkpoint(), bare, ignore=shutil.ignore_patterns("motion.*"))
    assert train_motion.main(["--checkpoint", str(bare), "--clips", str(tmp_path / "clips"),
                              "--camera-only"]) == 2  # no hand head to keep: named, status 2
    assert train_motion.main(["--checkpoint", str(tmp_path), "--synthetic", "2", "--clips",
                              str(tmp_path / "clips")]) == 2  # not a checkpoint: named, status 2

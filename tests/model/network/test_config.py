"""Model configs: presets, derived sizes, validation naming the field, JSON round trip."""

from __future__ import annotations

import dataclasses
import json

import pytest

from dtwm_data import keys
from dtwm_model.network.config import LoRAConfig, ModelConfig, TactileConfig, TransformerConfig, load_model_config


@pytest.mark.parametrize("name", ["full", "tiny"])
def test_preset_json_round_trip(name, tmp_path):
    cfg = ModelConfig.preset(name)
    assert ModelConfig.from_json(cfg.to_json()) == cfg
    path = tmp_path / "m.json"
    cfg.to_json(path)
    assert ModelConfig.from_json(path) == cfg
    assert load_model_config(path) == cfg


def test_full_preset_is_the_paper_shape():
    cfg = ModelConfig.preset("full")
    t = cfg.transformer
    assert (t.num_layers, t.num_attention_heads, t.attention_head_dim, t.ffn_dim) == \
        (30, 24, 128, 14336)
    assert (t.inner_dim, t.text_dim, t.freq_dim, t.patch_size) == (3072, 4096, 256, (1, 2, 2))
    assert (cfg.in_channels, cfg.pretrained_in_channels, cfg.out_channels) == (148, 100, 48)
    assert cfg.tactile.injection_blocks == (0, 6, 12, 18, 24)
    assert cfg.tactile.num_channels == (keys.NUM_CHANNELS["left"], keys.NUM_CHANNELS["right"])
    assert (cfg.tactile.sigma_train, cfg.tactile.sigma_eval) == (1.8, 3.0)
    assert cfg.tactile.num_latent_frames == keys.LATENT_FRAMES
    assert (cfg.lora.rank, cfg.lora.alpha, cfg.lora.dense) == (64, 64.0, False)
    kw = cfg.diffusers_kwargs()
    assert kw["in_channels"] == 148 and kw["out_channels"] == 48


def test_tiny_preset_in_channels_follow_latent_channels():
    cfg = ModelConfig.preset("tiny")
    assert cfg.transformer.inner_dim == 128 and cfg.lora.dense
    other = dataclasses.replace(cfg, latent_channels=32)
    assert other.in_channels == 3 * 32 + 4 and other.pretrained_in_channels == 2 * 32 + 4


@pytest.mark.parametrize("make, field", [
    (lambda: TactileConfig(variant="bogus"), "TactileConfig.variant"),
    (lambda: TactileConfig(sigma_train=0.0), "sigma"),
    (lambda: TactileConfig(injection_blocks=(0, 0)), "injection_blocks"),
    (lambda: TactileConfig(num_pixel_frames=48), "num_pixel_frames"),
    (lambda: TransformerConfig(patch_size=(1, 2)), "patch_size"),
    (lambda: TransformerConfig(num_layers=0), "num_layers"),
    (lambda: LoRAConfig(rank=-1), "LoRAConfig.rank"),
    (lambda: ModelConfig(tactile=TactileConfig(injection_blocks=(0, 30))), "injection_blocks"),
    (lambda: ModelConfig(latent_channels=0), "latent_channels"),
])
def test_validation_names_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_unknown_fields_and_files_are_named(tmp_path):
    with pytest.raises(ValueError, match="unknown field"):
        ModelConfig.from_dict({"name": "x", "bogus": 1})
    bad = ModelConfig.preset("tiny").to_dict()
    bad["transformer"]["bogus"] = 1
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="bad.json"):
        load_model_config(path)
    with pytest.raises(FileNotFoundError, match="nope.json"):
        load_model_config(tmp_path / "nope.json")
    with pytest.raises(KeyError, match="unknown model preset"):
        ModelConfig.preset("huge")


def test_pipeline_json_with_model_section(tmp_path):
    cfg = ModelConfig.preset("tiny")
    path = tmp_path / "pipeline.json"
    path.write_text(json.dumps({"model": cfg.to_dict(), "train": {"lr": 1e-4}}))
    assert load_model_config(path) == cfg

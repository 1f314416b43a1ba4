"""DTWMConfig presets, JSON round trip and validation."""

from __future__ import annotations

import json

import pytest

from dtwm_model.network.pipeline_config import CodecConfig, DTWMConfig, SamplerConfig, TextConfig, TrainConfig


@pytest.mark.parametrize("name", ["full", "tiny"])
def test_presets_round_trip(name, tmp_path):
    cfg = DTWMConfig.preset(name)
    cfg.to_json(tmp_path / "config.json")
    back = DTWMConfig.preset(str(tmp_path / "config.json"))
    assert back == cfg
    assert DTWMConfig.preset(str(tmp_path)) == cfg  # a checkpoint folder works too


def test_full_numbers_are_the_papers():
    cfg = DTWMConfig.full()
    assert (cfg.height, cfg.width, cfg.latent_hw, cfg.token_hw) == (384, 512, (24, 32), (12, 16))
    codec = cfg.codec
    assert (codec.z_dim, codec.spatial_factor, codec.base_dim, codec.decoder_base_dim) == (48, 16, 160, 256)
    assert (cfg.text.max_length, cfg.text.dim) == (512, 4096)
    t = cfg.train
    assert (t.learning_rate, t.betas, t.eps, t.weight_decay, t.warmup_steps, t.max_grad_norm) == \
        (3e-5, (0.9, 0.999), 1e-8, 0.01, 100, 1.0)
    assert (t.shift, t.num_train_timesteps, t.weight_observed, t.weight_first_chunk, t.weight_later,
            t.hand_weight, t.hand_sigma) == (12.0, 1000, 0.0, 1.0, 0.2, 5.0, 2.4)
    s = cfg.sampler
    assert (s.num_inference_steps, s.guidance_scale, s.shift, s.negative_prompt, s.observed_k) == \
        (30, 6.0, 12.0, "bad detailed", 12)


def test_validation_names_the_field(tmp_path):
    with pytest.raises(ValueError, match="TrainConfig.k_choices"):
        TrainConfig(k_choices=(4, 6))
    with pytest.raises(ValueError, match="CodecConfig.kind"):
        CodecConfig(kind="vqgan")
    with pytest.raises(ValueError, match="SamplerConfig.num_inference_steps"):
        SamplerConfig(num_inference_steps=0)
    with pytest.raises(ValueError, match="SamplerConfig.publish_size"):
        SamplerConfig(publish_size="144 x 192")
    with pytest.raises(ValueError, match="DTWMConfig.text.dim"):
        DTWMConfig(text=TextConfig(dim=512))
    with pytest.raises(ValueError, match="DTWMConfig.height"):
        DTWMConfig(height=100)
    data = DTWMConfig.tiny().to_dict()
    data["train"]["learning_rat"] = 1.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="bad.json.*learning_rat"):
        DTWMConfig.from_json(bad)
    with pytest.raises(FileNotFoundError, match="nothere"):
        DTWMConfig.preset("nothere")


def test_a_config_written_before_publish_size_reads_it_as_the_model_resolution(tmp_path):
    data = DTWMConfig.tiny().to_dict()
    assert data["sampler"].pop("publish_size") == "144x192"
    old = tmp_path / "config.json"
    old.write_text(json.dumps(data))
    assert DTWMConfig.from_json(old).sampler.publish_size is None
    assert DTWMConfig.full().sampler.publish_size is None  # the full model publishes its own size


def test_every_field_has_a_docstring():
    import ast
    import inspect

    from dtwm_model.network import pipeline_config

    tree = ast.parse(inspect.getsource(pipeline_config))
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name.endswith("Config"):
            body = node.body
            for i, item in enumerate(body):
                if isinstance(item, ast.AnnAssign):
                    nxt = body[i + 1] if i + 1 < len(body) else None
                    assert isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant), \
                        f"{node.name}.{item.target.id} has no docstring"


def test_inference_settings_resolve_null_to_the_models_own():
    s = SamplerConfig(num_inference_steps=4, guidance_scale=2.0)
    assert s.inference_settings(3.0, 1.0) == {"num_inference_steps": 4, "guidance_scale": 2.0,
                                              "footprint_sigma": 3.0, "tactile_scale": 1.0}
    set_ = SamplerConfig(footprint_sigma=1.5, tactile_scale=0.0)
    got = set_.inference_settings(3.0, 1.0)
    assert (got["footprint_sigma"], got["tactile_scale"]) == (1.5, 0.0)  # 0 disables, not "unset"

"""Loading Wan2.2-Fun-InP from the original layout, channel extension, LoRA and trainables."""

from __future__ import annotations

import dataclasses
import json

import pytest
import torch
from diffusers import WanTransformer3DModel
from safetensors.torch import save_file

from dtwm_model.network.config import LoRAConfig, ModelConfig
from dtwm_model.network.loading import (
    apply_lora,
    build_model,
    load_trainable_state_dict,
    load_wan_transformer,
    lora_target_modules,
    parameter_counts,
    trainable_parameter_groups,
    trainable_state_dict,
)

CFG = ModelConfig.preset("tiny")
Z = CFG.latent_channels

# diffusers name fragment -> Wan original (the release's module names), written out by hand
# from Wan's model.py so the test does not reuse the converter it checks.
_TO_ORIGINAL = [
    ("condition_embedder.time_embedder.linear_1", "time_embedding.0"),
    ("condition_embedder.time_embedder.linear_2", "time_embedding.2"),
    ("condition_embedder.text_embedder.linear_1", "text_embedding.0"),
    ("condition_embedder.text_embedder.linear_2", "text_embedding.2"),
    ("condition_embedder.time_proj", "time_projection.1"),
    (".attn1.", ".self_attn."), (".attn2.", ".cross_attn."),
    (".to_q.", ".q."), (".to_k.", ".k."), (".to_v.", ".v."), (".to_out.0.", ".o."),
    (".ffn.net.0.proj.", ".ffn.0."), (".ffn.net.2.", ".ffn.2."),
    (".norm2.", ".norm3."),  # Wan's cross-attention norm is norm3
    ("proj_out.", "head.head."),
]


def _to_original(name: str) -> str:
    if name == "scale_shift_table":
        return "head.modulation"
    if name.startswith("blocks.") and name.endswith(".scale_shift_table"):
        return name.replace("scale_shift_table", "modulation")
    for a, b in _TO_ORIGINAL:
        name = name.replace(a, b)
    return name


def _reference_model(seed=0) -> WanTransformer3DModel:
    """A 2z + 4 channel tiny Wan2.2-Fun-InP stand-in with random weights."""
    torch.manual_seed(seed)
    kwargs = dict(CFG.diffusers_kwargs(), in_channels=CFG.pretrained_in_channels)
    return WanTransformer3DModel(**kwargs).double().eval()


def _write_original(folder, model: WanTransformer3DModel, shards: int = 1) -> None:
    t = CFG.transformer
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "config.json").write_text(json.dumps({
        "_class_name": "WanModel", "model_type": "ti2v", "dim": t.inner_dim,
        "ffn_dim": t.ffn_dim, "freq_dim": t.freq_dim, "in_dim": CFG.pretrained_in_channels,
        "num_heads": t.num_attention_heads, "num_layers": t.num_layers,
        "out_dim": Z, "text_len": 512, "eps": 1e-6, "text_dim": t.text_dim}))
    state = {_to_original(k): v.contiguous() for k, v in model.state_dict().items()}
    assert "blocks.0.self_attn.q.weight" in state and "head.modulation" in state
    assert "blocks.0.norm3.weight" in state and "time_projection.1.weight" in state
    names = sorted(state)
    if shards == 1:
        save_file(state, str(folder / "diffusion_pytorch_model.safetensors"))
        return
    weight_map = {}
    for i in range(shards):
        fname = f"diffusion_pytorch_model-{i + 1:05d}-of-{shards:05d}.safetensors"
        part = {n: state[n] for n in names[i::shards]}
        save_file(part, str(folder / fname))
        weight_map.update({n: fname for n in part})
    (folder / "diffusion_pytorch_model.safetensors.index.json").write_text(
        json.dumps({"weight_map": weight_map}))


def _inputs(b=2, t=5, h=8, w=8, seed=0):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(b, CFG.in_channels, t, h, w, generator=g, dtype=torch.float64)
    text = torch.randn(b, 6, CFG.transformer.text_dim, generator=g, dtype=torch.float64)
    ts = torch.rand(b, t, generator=g, dtype=torch.float64) * 1000
    return x, text, ts


@pytest.mark.parametrize("shards", [1, 3])
def test_converted_extended_model_equals_pretrained(tmp_path, shards):
    ref = _reference_model()
    _write_original(tmp_path / "wan", ref, shards)
    loaded = load_wan_transformer(tmp_path / "wan", CFG).double().eval()
    assert loaded.config.in_channels == CFG.in_channels
    w = loaded.patch_embedding.weight
    assert torch.equal(w[:, :CFG.pretrained_in_channels], ref.patch_embedding.weight)
    assert torch.equal(w[:, CFG.pretrained_in_channels:], torch.zeros_like(w[:, 2 * Z + 4:]))
    x, text, ts = _inputs()
    tokens = ts.repeat_interleave(16, 1)  # per-token timesteps, (B, T * 4 * 4)
    with torch.no_grad():
        want = ref(x[:, :CFG.pretrained_in_channels], tokens, text, return_dict=False)[0]
        got = loaded(x, tokens, text, return_dict=False)[0]
        x[:, CFG.pretrained_in_channels:] = torch.randn_like(x[:, CFG.pretrained_in_channels:])
        got_other_skeleton = loaded(x, tokens, text, return_dict=False)[0]
    assert torch.allclose(got, want, atol=1e-10, rtol=0)
    assert torch.equal(got_other_skeleton, got)  # skeleton channels have no effect at init


def test_build_model_from_pretrained_runs_the_wrapper(tmp_path):
    ref = _reference_model(seed=3)
    _write_original(tmp_path / "wan", ref)
    model = build_model(CFG, pretrained=tmp_path / "wan", dtype=torch.float64).eval()
    x, text, ts = _inputs(t=5)
    with torch.no_grad():
        want = ref(x[:, :CFG.pretrained_in_channels], ts.repeat_interleave(16, 1), text,
                   return_dict=False)[0]
        got = model.forward_frames(x, ts, text, torch.tensor([4, 4]), None,
                                   chunks=torch.zeros(2, 5, dtype=torch.long))
    assert torch.allclose(got, want, atol=1e-10, rtol=0)


def test_missing_files_name_what_to_put_where(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_wan_transformer(tmp_path / "absent", CFG)
    folder = tmp_path / "wan"
    folder.mkdir()
    with pytest.raises(FileNotFoundError, match="config.json"):
        load_wan_transformer(folder, CFG)
    _write_original(folder, _reference_model())
    (folder / "diffusion_pytorch_model.safetensors").unlink()
    with pytest.raises(FileNotFoundError, match=r"safetensors.*" + str(folder)):
        load_wan_transformer(folder, CFG)


def test_shape_mismatch_names_the_field(tmp_path):
    _write_original(tmp_path / "wan", _reference_model())
    wider = dataclasses.replace(CFG, latent_channels=Z + 2)
    with pytest.raises(ValueError, match="in_dim"):
        load_wan_transformer(tmp_path / "wan", wider)
    deeper = dataclasses.replace(CFG, transformer=dataclasses.replace(CFG.transformer,
                                                                      num_layers=5))
    with pytest.raises(ValueError, match="num_layers"):
        load_wan_transformer(tmp_path / "wan", deeper)


def test_lora_targets_every_linear_and_freezes_the_rest():
    model = build_model(CFG).double()
    linears = lora_target_modules(model.transformer)
    # 10 per block (4 self-attn, 4 cross-attn, 2 FFN) + 5 condition embedder + proj_out
    assert len(linears) == 10 * CFG.transformer.num_layers + 6
    x, text, ts = _inputs(t=5)
    with torch.no_grad():
        before = model(x, 500.0, text, 4)
    apply_lora(model, LoRAConfig(rank=4, alpha=4.0))
    counts = parameter_counts(model)
    assert counts["lora_modules"] == len(linears)
    with torch.no_grad():
        assert torch.equal(model(x, 500.0, text, 4), before)  # LoRA B starts at zero
    groups = trainable_parameter_groups(model)
    assert set(groups) == {"lora", "patch_embedding", "tactile"}
    ids = [id(p) for ps in groups.values() for p in ps]
    assert len(ids) == len(set(ids))  # disjoint
    trainable = {id(p) for p in model.parameters() if p.requires_grad}
    assert trainable == set(ids)
    assert counts["trainable"] == sum(p.numel() for p in model.parameters() if p.requires_grad)
    tactile_ids = {id(p) for p in model.tactile.parameters()}
    lora_names = [n for n, p in model.named_parameters() if id(p) in {id(q) for q in groups["lora"]}]
    assert all("lora_" in n for n in lora_names) and not tactile_ids & {id(p) for p in groups["lora"]}


def test_rank_zero_trains_the_transformer_densely():
    model = apply_lora(build_model(CFG))
    groups = trainable_parameter_groups(model)
    assert set(groups) == {"transformer", "patch_embedding", "tactile"}
    assert all(p.requires_grad for p in model.parameters())
    assert sum(p.numel() for ps in groups.values() for p in ps) == \
        sum(p.numel() for p in model.parameters())


def test_trainable_state_dict_round_trip():
    a = apply_lora(build_model(CFG), LoRAConfig(rank=2, alpha=2.0))
    with torch.no_grad():
        for p in trainable_parameter_groups(a)["lora"]:
            p.normal_()
    sd = trainable_state_dict(a)
    assert sd and all("lora_" in k or "patch_embedding" in k or k.startswith("tactile.")
                      for k in sd)
    torch.manual_seed(5)
    b = apply_lora(build_model(CFG), LoRAConfig(rank=2, alpha=2.0))
    load_trainable_state_dict(b, sd)
    got = trainable_state_dict(b)
    assert all(torch.equal(got[k], sd[k]) for k in sd)
    with pytest.raises(ValueError, match="missing"):
        load_trainable_state_dict(b, {k: v for k, v in list(sd.items())[1:]}, "ckpt.safetensors")


@pytest.mark.parametrize("variant", ["dtwm", "vtwm"])
def test_checkpoint_from_before_the_shared_observed_embedding_loads(variant):
    """Old layout: no ``tactile.embedding.observed.weight``; VT-WM held ``tactile.observed``."""
    cfg = dataclasses.replace(CFG, tactile=dataclasses.replace(CFG.tactile, variant=variant))
    a = build_model(cfg)
    sd = trainable_state_dict(a)
    obs = sd.pop("tactile.embedding.observed.weight")
    if variant == "vtwm":
        sd["tactile.observed.weight"] = obs
    b = build_model(cfg)
    load_trainable_state_dict(b, sd)
    got = b.tactile.embedding.observed.weight
    assert torch.equal(got, obs) if variant == "vtwm" else torch.equal(got, torch.zeros_like(obs))


def test_truncated_pretrained_shard_is_named(tmp_path):
    from dtwm_model.network.loading import load_original_state_dict

    _write_original(tmp_path, _reference_model(), shards=2)
    shard = sorted(tmp_path.glob("*.safetensors"))[1]
    shard.write_bytes(shard.read_bytes()[:64])
    with pytest.raises(ValueError, match=rf"{shard.name}: not a readable safetensors file"):
        load_original_state_dict(tmp_path)

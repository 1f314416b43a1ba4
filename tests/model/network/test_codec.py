"""Codecs: PCA block codec grouping/reconstruction and the Wan2.2 VAE wrapper + key conversion."""

from __future__ import annotations

import math
import re

import pytest
import torch

from dtwm_model.network.codec import PCABlockCodec, WanVAECodec, build_codec, convert_wan22_vae_state_dict
from dtwm_model.network.pipeline_config import CodecConfig


def smooth_video(seed: int, frames: int = 9, h: int = 32, w: int = 48) -> torch.Tensor:
    """(3, F, H, W) in [-1, 1]: low-frequency moving sinusoids (PCA-friendly)."""
    g = torch.Generator().manual_seed(seed)
    t = torch.arange(frames).view(frames, 1, 1).float()
    y = torch.linspace(0, 1, h).view(1, h, 1)
    x = torch.linspace(0, 1, w).view(1, 1, w)
    out = []
    for _ in range(3):
        fy, fx, ph, v = torch.rand(4, generator=g) * torch.tensor([2.0, 2.0, 6.28, 0.2])
        out.append(0.7 * torch.sin(2 * math.pi * (fy * y + fx * x) + ph + v * t))
    return torch.stack(out)


def fitted_pca(z_dim: int = 32) -> PCABlockCodec:
    return PCABlockCodec(z_dim=z_dim, block=8).fit(smooth_video(s) for s in range(12))


def test_pca_shapes_and_grouping():
    codec = fitted_pca()
    video = smooth_video(99)[None]
    lat = codec.encode(video)
    assert lat.shape == (1, 32, 3, 4, 6)  # T = 1 + (9-1)/4, 32/8 x 48/8
    assert codec.decode(lat).shape == video.shape
    changed = video.clone()
    changed[:, :, 5] += 0.3  # pixel frame 5 lies in group {5..8} = latent 2
    diff = (codec.encode(changed) - lat).abs().amax(dim=(0, 1, 3, 4))
    assert diff[2] > 1e-3 and diff[0] == 0 and diff[1] == 0


def test_pca_reconstruction_psnr_and_unit_scale():
    codec = fitted_pca()
    video = smooth_video(123)[None]
    lat = codec.encode(video)
    rec = codec.decode(lat)
    mse = ((rec - video) ** 2).mean().item()
    psnr = 10 * math.log10(4.0 / mse)  # range [-1, 1] -> peak-to-peak 2
    assert psnr > 30, psnr
    # whitened latents: top components carry unit variance on training-like video
    assert 0.2 < lat[:, :4].std().item() < 5


def test_pca_state_round_trip_and_errors():
    codec = fitted_pca(16)
    clone = build_codec(CodecConfig(kind="pca", z_dim=16, spatial_factor=8), state=codec.state_dict())
    video = smooth_video(7)[None]
    assert torch.equal(clone.encode(video), codec.encode(video))
    with pytest.raises(ValueError, match="1 \\+ 4k"):
        codec.encode(torch.zeros(1, 3, 8, 32, 48))
    with pytest.raises(ValueError, match="multiples of 8"):
        codec.encode(torch.zeros(1, 3, 5, 30, 48))


# ------------------------------------------------------------------------ Wan VAE wrapper
def tiny_wan_cfg(**kw) -> CodecConfig:
    z = 8
    return CodecConfig(kind="wan", z_dim=z, base_dim=16, decoder_base_dim=24, dim_mult=(1, 2, 2, 2),
                       num_res_blocks=1, latents_mean=tuple(0.1 * i for i in range(z)),
                       latents_std=tuple(1.0 + 0.1 * i for i in range(z)), **kw)


def to_original_layout(state: dict, num_res_blocks: int) -> dict:
    """diffusers names -> the original Wan2.2 vae2_2.py module names (independent inverse)."""
    parts = {"norm1.gamma": "residual.0.gamma", "conv1.weight": "residual.2.weight",
             "conv1.bias": "residual.2.bias", "norm2.gamma": "residual.3.gamma",
             "conv2.weight": "residual.6.weight", "conv2.bias": "residual.6.bias",
             "conv_shortcut.weight": "shortcut.weight", "conv_shortcut.bias": "shortcut.bias"}
    fixed = {"quant_conv": "conv1", "post_quant_conv": "conv2", "encoder.conv_in": "encoder.conv1",
             "decoder.conv_in": "decoder.conv1", "encoder.norm_out": "encoder.head.0",
             "encoder.conv_out": "encoder.head.2", "decoder.norm_out": "decoder.head.0",
             "decoder.conv_out": "decoder.head.2"}
    out = {}
    for key, value in state.items():
        prefix, _, leaf = key.rpartition(".")
        if prefix in fixed:
            out[f"{fixed[prefix]}.{leaf}"] = value
            continue
        if m := re.match(r"(\w+)\.mid_block\.attentions\.0\.(.+)", key):
            out[f"{m[1]}.middle.1.{m[2]}"] = value
        elif m := re.match(r"(\w+)\.mid_block\.resnets\.(\d)\.(.+)", key):
            out[f"{m[1]}.middle.{2 * int(m[2])}.{parts[m[3]]}"] = value
        elif m := re.match(r"encoder\.down_blocks\.(\d+)\.resnets\.(\d+)\.(.+)", key):
            out[f"encoder.downsamples.{m[1]}.downsamples.{m[2]}.{parts[m[3]]}"] = value
        elif m := re.match(r"encoder\.down_blocks\.(\d+)\.downsampler\.(.+)", key):
            out[f"encoder.downsamples.{m[1]}.downsamples.{num_res_blocks}.{m[2]}"] = value
        elif m := re.match(r"decoder\.up_blocks\.(\d+)\.resnets\.(\d+)\.(.+)", key):
            out[f"decoder.upsamples.{m[1]}.upsamples.{m[2]}.{parts[m[3]]}"] = value
        elif m := re.match(r"decoder\.up_blocks\.(\d+)\.upsampler\.(.+)", key):
            out[f"decoder.upsamples.{m[1]}.upsamples.{num_res_blocks + 1}.{m[2]}"] = value
        else:
            raise AssertionError(f"unmapped key {key}")
    return out


def test_wan_vae_wrapper_shapes_and_normalisation():
    torch.manual_seed(0)
    cfg = tiny_wan_cfg()
    codec = WanVAECodec(cfg)
    assert (codec.z_dim, codec.spatial_factor, codec.temporal_factor) == (8, 16, 4)
    video = torch.rand(1, 3, 9, 32, 32) * 2 - 1
    lat = codec.encode(video)
    assert lat.shape == (1, 8, 3, 2, 2)
    raw = codec.vae.encode(video).latent_dist.mode()
    mean = torch.tensor(cfg.latents_mean).view(1, -1, 1, 1, 1)
    std = torch.tensor(cfg.latents_std).view(1, -1, 1, 1, 1)
    torch.testing.assert_close(lat, (raw - mean) / std)
    assert codec.decode(lat).shape == video.shape


def test_wan_vae_loads_original_key_layout(tmp_path):
    torch.manual_seed(1)
    cfg = tiny_wan_cfg()
    source = WanVAECodec(cfg)
    original = to_original_layout(source.vae.state_dict(), cfg.num_res_blocks)
    assert convert_wan22_vae_state_dict(original).keys() == source.vae.state_dict().keys()
    path = tmp_path / "Wan2.2_VAE.pth"
    torch.save(original, path)
    loaded = build_codec(tiny_wan_cfg(vae_path=str(path)))
    video = torch.rand(1, 3, 5, 32, 32) * 2 - 1
    torch.testing.assert_close(loaded.encode(video), source.encode(video), rtol=0, atol=0)


def test_wan_vae_missing_file_names_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="Wan2.2_VAE.pth.*vae_path"):
        build_codec(tiny_wan_cfg(vae_path=str(tmp_path / "Wan2.2_VAE.pth")))


def test_unwhitened_pca_latent_error_is_pixel_error():
    """One shared scale per group kind: latent distances are pixel distances up to that scale,
    so a latent loss weighs every component by its share of the pixels."""
    codec = PCABlockCodec(z_dim=16, block=8, whiten=False).fit(smooth_video(s) for s in range(12))
    assert torch.all(codec.group_scale == codec.group_scale[0])
    assert torch.all(codec.first_scale == codec.first_scale[0])
    a = codec.encode(smooth_video(50)[None])
    b = a + 0.01 * torch.randn(a.shape, generator=torch.Generator().manual_seed(0))
    # groups only (latents 1..): decode is linear there with orthonormal rows
    da, db = codec.decode(a), codec.decode(b)
    pixel = ((da - db)[:, :, 1:] ** 2).sum()
    latent = ((a - b)[:, :, 1:] ** 2).sum() * codec.group_scale[0] ** 2
    torch.testing.assert_close(pixel, latent, rtol=1e-3, atol=0)


def test_bundled_codec_round_trip_clears_the_floor(synth_episode_clips):
    """The issue's target for the tiny preset's codec, on clips of the shared synthetic corpus:
    the round trip of the true future beats the held frame K by >= 4 dB and >= 0.15 SSIM."""
    import numpy as np

    from dtwm_data.clips import ClipStore
    from dtwm_model import checkpoint as ckpt
    from dtwm_model.training.heldout import codec_round_trip

    store = ClipStore(synth_episode_clips)
    cfg = ckpt.read_config(ckpt.bundled_checkpoint())
    codec = build_codec(cfg.codec, state=ckpt.read_codec_state(ckpt.bundled_checkpoint()))
    rows = [codec_round_trip(codec, store.load(c), (cfg.height, cfg.width)) for c in store.clip_ids[:4]]
    psnr = np.mean([r["round_trip_psnr"] - r["held_psnr"] for r in rows])
    ssim = np.mean([r["round_trip_ssim"] - r["held_ssim"] for r in rows])
    assert psnr >= 4.0 and ssim >= 0.15, (psnr, ssim)


def test_decode_difference_is_the_linear_part_of_decode():
    """The pixel loss decodes latent errors: decode(a) - decode(b) where nothing clamps."""
    codec = PCABlockCodec(z_dim=16, block=8, whiten=False).fit(smooth_video(s) for s in range(12))
    a = codec.encode(smooth_video(50)[None] * 0.5)
    b = a + 0.01 * torch.randn(a.shape, generator=torch.Generator().manual_seed(0))
    delta = (b - a).requires_grad_(True)
    diff = codec.decode_difference(delta)
    torch.testing.assert_close(diff, codec.decode(b) - codec.decode(a), rtol=0, atol=1e-5)
    diff.abs().sum().backward()
    assert delta.grad is not None and torch.isfinite(delta.grad).all()

"""Sampler speed: naive (no observed-block cache, guidance branches unbatched) vs cached + batched.

    python benchmarks/sampler.py                                  # tiny config, CPU
    python benchmarks/sampler.py --config full --device cuda --with-codec --forward   # GPU check
    python benchmarks/sampler.py --config full --layers 1 --steps 2   # full width, CPU smoke

Random weights (the zero-initialised skeleton channels and tactile injector are given small
random values, so every path does work) and random conditioning in the deployment layout
(K = 12: 4 observed + 9 predicted latent frames, CFG 6 against a second prompt). Both samplers
start from the same noise; the script prints seconds per prediction for each, their ratio, and
the largest difference of the outputs (they must agree within float tolerance). With
``--forward`` it also times one full forward, with ``--with-codec`` one codec encode + decode of
a 49-frame clip, and on CUDA the peak GPU memory.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import torch

from dtwm_data import keys
from dtwm_model.network.pipeline_config import PAPER_SAMPLER


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="tiny", help="tiny | full | DTWMConfig JSON")
    p.add_argument("--device", default="cpu")
    p.add_argument("--dtype", default=None, help="float32 | bfloat16 (default: bf16 on CUDA, fp32 on CPU)")
    p.add_argument("--steps", type=int, default=None, help="denoising steps (default: the config's, 30)")
    p.add_argument("--guidance", type=float, default=PAPER_SAMPLER["guidance_scale"],
                   help="CFG scale (default 6.0, the paper's)")
    p.add_argument("--repeats", type=int, default=1, help="timed predictions per sampler")
    p.add_argument("--layers", type=int, default=None, help="override the number of blocks (smoke runs)")
    p.add_argument("--forward", action="store_true", help="also time one full forward")
    p.add_argument("--with-codec", action="store_true", help="also time codec encode + decode")
    p.add_argument("--seed", type=int, default=0)
    return p.parse_args(argv)


def build(args):
    from dtwm_model.network.pipeline_config import DTWMConfig

    cfg = DTWMConfig.preset(args.config)
    if args.layers is not None:
        blocks = tuple(b for b in cfg.model.tactile.injection_blocks if b < args.layers) or (0,)
        cfg.model = dataclasses.replace(
            cfg.model, transformer=dataclasses.replace(cfg.model.transformer, num_layers=args.layers),
            tactile=dataclasses.replace(cfg.model.tactile, injection_blocks=blocks))
    device = torch.device(args.device)
    dtype = getattr(torch, args.dtype) if args.dtype else (torch.bfloat16 if device.type == "cuda" else torch.float32)
    return cfg, random_model(cfg, device, dtype, args.seed), device, dtype


def random_model(cfg, device: torch.device, dtype: torch.dtype, seed: int = 0):
    """A ``DTWMTransformer`` of ``cfg`` with random weights, built on ``device`` in ``dtype``."""
    from dtwm_model.network.dtwm import DTWMTransformer

    torch.manual_seed(seed)
    default = torch.get_default_dtype()
    torch.set_default_dtype(dtype)  # initialise directly in the target dtype (5B parameters)
    try:
        with device:
            model = DTWMTransformer(cfg.model)
    finally:
        torch.set_default_dtype(default)
    with torch.no_grad():
        for name, p in model.named_parameters():
            if name.startswith("tactile.") or "patch_embedding" in name:
                p.add_(torch.randn_like(p) * 0.02)
    return model.eval().requires_grad_(False)


def random_inputs(cfg, device, generator):
    from dtwm_model.network.inputs import ModelInputs, inpaint_mask
    from dtwm_model.network.tactile import TactileInputs

    z, (h, w), t = cfg.model.latent_channels, cfg.latent_hw, keys.LATENT_FRAMES
    k, m = keys.OBSERVED_K, keys.OBSERVED_K // keys.TEMPORAL_GROUP

    def rand(*shape):
        return torch.randn(*shape, generator=generator)

    reference = rand(1, z, t, h, w)
    reference[:, :, m + 1:] = 0.1
    tactile = TactileInputs(readings=(rand(1, keys.CLIP_FRAMES, cfg.model.tactile.num_channels[0]),
                                      rand(1, keys.CLIP_FRAMES, cfg.model.tactile.num_channels[1])),
                            centroids=torch.rand(1, t, 2, 2, generator=generator),
                            valid=torch.arange(t)[None, :, None].expand(1, t, 2) <= m)
    inputs = ModelInputs(mask=inpaint_mask(k, keys.CLIP_FRAMES, (h, w))[None], reference=reference,
                         skeleton=rand(1, z, t, h, w), tactile=tactile, observed_k=torch.tensor([k]),
                         prompts=["benchmark"])
    text = rand(2, cfg.text.max_length, cfg.text.dim)
    return inputs.to(device), text.to(device)


def sync(device):
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def time_sampler(model, inputs, text, cfg, device, cached: bool, repeats: int):
    from dtwm_model.inference.sampler import DTWMSampler

    scfg = dataclasses.replace(cfg.sampler, use_kv_cache=cached, batch_guidance=cached, seed=0)
    sampler = DTWMSampler(scfg)
    best, out = float("inf"), None
    for _ in range(repeats):
        sync(device)
        t0 = time.perf_counter()
        out = sampler(model, inputs, text[:1], text[1:])
        sync(device)
        best = min(best, time.perf_counter() - t0)
    return best, out


def time_forward(model, inputs, text, device, dtype):
    x = inputs.model_input(torch.randn_like(inputs.reference)).to(dtype)
    t = torch.tensor([500.0], device=device)
    with torch.no_grad():
        model(x, t, text[:1].to(dtype), keys.OBSERVED_K, tactile=inputs.tactile)  # warm-up
        sync(device)
        t0 = time.perf_counter()
        model(x, t, text[:1].to(dtype), keys.OBSERVED_K, tactile=inputs.tactile)
        sync(device)
    return time.perf_counter() - t0


def time_codec(cfg, device, dtype):
    from dtwm_model.network.codec import build_codec

    codec = build_codec(dataclasses.replace(cfg.codec, vae_path=None)).to(device)
    if cfg.codec.kind == "wan":
        codec.vae.to(dtype)
    video = torch.rand(1, 3, keys.CLIP_FRAMES, cfg.height, cfg.width, device=device) * 2 - 1
    sync(device)
    t0 = time.perf_counter()
    lat = codec.encode(video)
    sync(device)
    t1 = time.perf_counter()
    codec.decode(lat)
    sync(device)
    return t1 - t0, time.perf_counter() - t1, tuple(lat.shape)


def main(argv=None) -> int:
    args = parse_args(argv)
    cfg, model, device, dtype = build(args)
    cfg.sampler = dataclasses.replace(cfg.sampler, guidance_scale=args.guidance)
    if args.steps is not None:
        cfg.sampler = dataclasses.replace(cfg.sampler, num_inference_steps=args.steps)
    g = torch.Generator().manual_seed(args.seed)
    inputs, text = random_inputs(cfg, device, g)
    inputs, text = inputs.to(device=device, dtype=dtype), text.to(dtype)
    n_params = sum(p.numel() for p in model.parameters())
    print(f"config {cfg.name}: {n_params:,} parameters, {cfg.model.transformer.num_layers} blocks, "
          f"{cfg.height}x{cfg.width} -> latents {cfg.latent_hw}, {dtype}, {device}; "
          f"{cfg.sampler.num_inference_steps} steps, CFG {cfg.sampler.guidance_scale}")
    if device.type == "cuda":
        torch.cuda.reset_peak_memory_stats(device)
    if args.forward:
        print(f"one forward (B=1, all 13 latent frames): {time_forward(model, inputs, text, device, dtype):.3f} s")
    time_sampler(model, inputs, text, dataclasses.replace(cfg, sampler=dataclasses.replace(
        cfg.sampler, num_inference_steps=1)), device, True, 1)  # warm-up (kernels, allocator)
    naive_s, naive = time_sampler(model, inputs, text, cfg, device, cached=False, repeats=args.repeats)
    fast_s, fast = time_sampler(model, inputs, text, cfg, device, cached=True, repeats=args.repeats)
    diff = (fast.latents - naive.latents).abs().max().item()
    scale = naive.latents.abs().max().item()
    print(f"naive  (no cache, 2 calls/step): {naive_s:.3f} s per prediction "
          f"({naive.timings['model_calls']} model calls)")
    print(f"cached (K/V cache, batched CFG): {fast_s:.3f} s per prediction ({fast.timings['model_calls']} model calls)")
    print(f"speed-up naive / cached: {naive_s / fast_s:.2f}x")
    print(f"max |cached - naive| = {diff:.3e} (output max {scale:.3f}); "
          f"{'EQUAL within tolerance' if diff <= 2e-2 * max(scale, 1.0) else 'MISMATCH'}")
    if args.with_codec:
        enc, dec, shape = time_codec(cfg, device, dtype)
        print(f"codec ({cfg.codec.kind}): encode 49 frames {enc:.3f} s -> {shape}, decode {dec:.3f} s")
    if device.type == "cuda":
        print(f"peak GPU memory: {torch.cuda.max_memory_allocated(device) / 2**30:.2f} GiB")
    return 0 if diff <= 2e-2 * max(scale, 1.0) else 1


if __name__ == "__main__":
    sys.exit(main())

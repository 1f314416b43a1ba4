"""Scratch pilot (not shipped): coarse-flow warp of frame K + latent change, 1-step regression.

usage: python warp.py train OUT STEPS [flow|noflow]  |  python warp.py eval CKPT_OUT [flow|noflow]
"""
import sys, json, time, argparse
from pathlib import Path
import numpy as np
import torch
import torch.nn.functional as F

import dtwm_model.dtwm as dtwm_mod
from dtwm_model import parameterisation

Z = 64
MODE = sys.argv[4] if sys.argv[1] == "train" and len(sys.argv) > 4 else (sys.argv[3] if len(sys.argv) > 3 else "noflow")
USE_FLOW = MODE in ("flow", "pureflow")
PURE = MODE == "pureflow"  # no free change term: the forecast is frame K warped, nothing else


def widen(transformer):
    parameterisation.zero_output_layer(transformer)
    if USE_FLOW:
        old = transformer.proj_out
        p = int(np.prod(transformer.config.patch_size))
        new = torch.nn.Linear(old.in_features, p * (Z + 2))
        torch.nn.init.zeros_(new.weight); torch.nn.init.zeros_(new.bias)
        transformer.proj_out = new


dtwm_mod.zero_output_layer = widen


def project(codec, video):
    first, rest = codec._to_blocks(video)
    z0 = (first - codec.first_mean) @ codec.first_basis.T / codec.first_scale
    zr = (rest - codec.group_mean) @ codec.group_basis.T / codec.group_scale
    return torch.cat([z0[:, None], zr], dim=1).permute(0, 4, 1, 2, 3)


def warp_x0(codec, out, reference, k):
    """x0 = encode(frame K warped by the coarse flow) + change; out (B, 66, T, h, w)."""
    change = out[:, :Z]
    if not USE_FLOW:
        return reference + change
    B, _, T, h, w = out.shape
    H, W = h * codec.spatial_factor, w * codec.spatial_factor
    video = codec.decode(reference)  # (B,3,F,H,W) -- frames > K = frame K held
    frame_k = video[:, :, k]  # (B,3,H,W)
    m = k // 4
    flow = out[:, Z:Z + 2] * 8.0  # pixels at model resolution (x, y)
    flow = flow.clone()
    flow[:, :, : m + 1] = 0
    frames = [video[:, :, : k + 1]]
    ys, xs = torch.meshgrid(torch.linspace(-1, 1, H), torch.linspace(-1, 1, W), indexing="ij")
    base = torch.stack([xs, ys], -1)[None]  # (1,H,W,2)
    for f in range(k + 1, video.shape[2]):
        t = (f - 1) // 4 + 1
        a = (f - 4 * (t - 1)) / 4.0
        ft = (1 - a) * flow[:, :, t - 1] + a * flow[:, :, t]  # (B,2,h,w)
        ft = F.interpolate(ft, size=(H, W), mode="bilinear", align_corners=False)
        grid = base + torch.stack([ft[:, 0] * 2 / W, ft[:, 1] * 2 / H], -1)
        frames.append(F.grid_sample(frame_k, grid, mode="bilinear", padding_mode="border",
                                    align_corners=True)[:, :, None])
    warped = project(codec, torch.cat(frames, 2))
    return warped if PURE else warped + change


def objective(trainer):
    from dtwm_model.training import loss_weights, pixel_weights

    def call(model, inputs, text, generator):
        x0 = inputs.latents
        b = x0.shape[0]
        noise = torch.randn(x0.shape, generator=generator)
        out = model(inputs.model_input(noise), torch.full((b,), 1000.0), text, inputs.observed_k,
                    tactile=inputs.tactile)
        k = int(inputs.observed_k[0])
        assert (inputs.observed_k == k).all()
        pred = warp_x0(trainer.builder.codec, out.float(), inputs.reference.float(), k)
        weight = loss_weights(inputs, trainer.tc)
        codec = trainer.builder.codec
        err = codec.decode_difference(pred - x0.float()).abs()
        weight = pixel_weights(weight, codec.spatial_factor, codec.temporal_factor)
        loss = (err * weight).sum() / (weight.sum() * 3)
        return loss, {"sigma": 1.0, "k": float(k)}
    return call


def train(out, steps):
    from dtwm_model.commands.train import build_trainer
    cfg_path = "/tmp/pilot/cfg_B.json"
    ns = argparse.Namespace(
        config=cfg_path, variant=None, clips=Path("/tmp/pilot/work/clips"), out=Path(out), split="all", steps=steps,
        batch_size=4, lr=None, seed=0, log_every=None, save_every=steps, resume=None, init=None, stats=None,
        transformer=None, vae=None, text_encoder=None, latent_cache=None, max_clips=None, no_progress=True,
        heldout=None, heldout_clips=0)
    trainer = build_trainer(ns)
    # one K per batch (the warp loop indexes frame K): the pilot trains at K = 12 only
    trainer.tc.k_choices = (12,)
    trainer.objective = objective(trainer)
    trainer.pre_encode(progress=False)
    t0 = time.time()
    trainer.train(progress=False)
    print("trained", steps, "in", time.time() - t0)
    torch.save({k: v for k, v in trainer.raw_model.state_dict().items()}, Path(out) / "pilot_state.pt")


@torch.no_grad()
def evaluate(out, max_clips=24):
    sys.path.insert(0, "/work/main/benchmarks")
    from default_vs_trivial import score, comparison, summarise
    from dtwm_data.clips import ClipStore
    from dtwm_model.predictor import Predictor, window_from_clip
    from dtwm_model.inputs import to_uint8
    from dtwm_eval.metrics import resize_frames

    p = Predictor.from_checkpoint(out)
    store = ClipStore("/tmp/pilot/eval/clips")
    k = 12
    rows = []
    for cid in store.clip_ids[:max_clips]:
        s = store.load(cid)
        gt = np.asarray(s.video[k + 1:])
        inputs = p.builder.window_inputs(window_from_clip(s, k), k)
        pos, _ = p.prompt_embeddings(inputs.prompts[0])
        noise = torch.randn(inputs.reference.shape, generator=torch.Generator().manual_seed(0))
        o = p.model(inputs.model_input(noise), torch.full((1,), 1000.0), pos, inputs.observed_k,
                    tactile=inputs.tactile)
        x0 = warp_x0(p.codec, o.float(), inputs.reference.float(), k)
        video = p.codec.decode(x0)[0, :, k + 1:]
        pred = resize_frames(to_uint8(video), gt.shape[1:3])
        from dtwm_model.inputs import frames_to_tensor
        fk = to_uint8(frames_to_tensor(np.asarray(s.video[k:k + 1]), (96, 128)))
        held = resize_frames(np.repeat(fk, len(gt), 0), gt.shape[1:3])
        cen, ok = s.centroids[k + 1:], s.centroid_valid[k + 1:]
        rows.append({"clip_id": cid, "model": score(pred, gt, cen, ok, s.centroids[k], s.centroid_valid[k]),
                     "trivial": score(held, gt, cen, ok, s.centroids[k], s.centroid_valid[k])})
    print(summarise(comparison(rows)))
    json.dump(rows, open(Path(out) / "pilot_eval.json", "w"))


if __name__ == "__main__":
    if sys.argv[1] == "train":
        train(sys.argv[2], int(sys.argv[3]))
    else:
        evaluate(sys.argv[2])

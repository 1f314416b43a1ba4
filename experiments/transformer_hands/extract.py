"""Transformer features, the hand head's forecast and the true hand moves of sliding windows.

    python -m experiments.transformer_hands.extract --corpus WORK/corpus --out WORK/feat_0.npz \
        --part 0 --parts 2 --stride 4

For every window ending at K (every ``stride`` frames of every episode, 13 observed frames, 36
to come) it runs the checkpoint's transformer once, as ``Predictor.predict`` does at one step,
and keeps the last block's video tokens (the input of ``norm_out``), together with what the motion
layer's hand head forecasts from the same window and the true displacement of each hand. The
window is filled causally, as the node fills it (``joints.fill_until``); the targets use the
whole-episode fill (ground truth, never an input).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from dtwm_data import keys


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--corpus", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--checkpoint", type=Path, default=None)
    p.add_argument("--stride", type=int, default=4)
    p.add_argument("--part", type=int, default=0)
    p.add_argument("--parts", type=int, default=1)
    p.add_argument("--tactile-scale", type=float, default=None)
    return p.parse_args(argv)


def episode_window(ep, frames: np.ndarray, start: int, k: int):
    """The ObservedWindow of episode frames start..start+k, filled as the node fills it."""
    from dtwm_data.joints import fill_until
    from dtwm_data.observed_window import ObservedWindow

    end = start + k
    joints, valid = fill_until(ep.joints, ep.joints_valid, start, end)
    n = k + 1
    return ObservedWindow(
        frames=frames[start:end + 1], pressure=np.asarray(ep.pressure[start:end + 1], np.float32),
        pressure_missing=np.zeros((n, 2), bool), joints=joints, joints_valid=valid,
        joints_missing=np.zeros((n, 2), bool), stamps=np.asarray(ep.ts[start:end + 1], np.float64),
        period=1.0 / keys.FPS, task=ep.instruction,
        joints_detected=np.asarray(ep.joints_valid[start:end + 1], bool))


class TokenTap:
    """Keeps the video tokens the transformer's head reads on its next call (``tokens``) and
    the tokens its first block reads (``inputs``: the patch-embedded latents, the ablation)."""

    def __init__(self, model):
        self.model, self.tokens = model, None
        head = model._head

        def wrapped(hidden, temb, b, n, h, w):
            self.tokens = hidden.detach().float().cpu()
            self.grid = (n, h, w)
            return head(hidden, temb, b, n, h, w)

        model._head = wrapped
        blocks = model._blocks

        def entry(tokens, *a, **kw):
            self.inputs = tokens.hidden.detach().float().cpu()
            return blocks(tokens, *a, **kw)

        model._blocks = entry


def main(argv=None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(1)
    from dtwm_data.episode import find_episodes, read_episode
    from dtwm_data.joints import fill_gaps
    from dtwm_data.motion_features import hand_features, hand_tracks
    from dtwm_model.inference.anchoring import motion_forecast
    from dtwm_model.inference.predictor import Predictor

    over = {} if args.tactile_scale is None else {"tactile_scale": args.tactile_scale}
    pred = Predictor.from_checkpoint(args.checkpoint, **over)
    tap = TokenTap(pred.model)
    layer = pred.active_motion_layer
    k = keys.OBSERVED_K
    hw = (pred.cfg.height, pred.cfg.width)
    eps = find_episodes(args.corpus)[args.part::args.parts]
    rows = {n: [] for n in ("tokens", "inputs", "mean", "move", "error", "truth", "truth_ok", "hand_ok",
                            "features", "episode", "k")}
    t0 = time.time()
    for e_i, path in enumerate(eps):
        ep = read_episode(path, check_video=False, load_raw=False)
        frames = np.stack(list(ep.iter_frames()))
        full_j, full_v = fill_gaps(ep.joints, ep.joints_valid, keys.MAX_INTERP_GAP)
        cen_all, ok_all = hand_tracks(full_j, full_v)
        T = ep.num_frames
        for start in range(0, T - keys.CLIP_FRAMES + 1, args.stride):
            win = episode_window(ep, frames, start, k)
            pred.predict(win, k)  # one step: one full forward, tapped
            fc = motion_forecast(layer, win, k, hw)
            cen, ok = hand_tracks(win.joints, win.joints_valid)
            feats = np.zeros((2, layer.num_features), np.float32)
            mean = np.zeros((2, keys.PREDICT_FRAMES, 2), np.float32)
            for h in range(2):
                if ok[k, h]:
                    feats[h] = hand_features(cen, ok, win.joints, win.pressure, k, h,
                                             layer.cfg.history, layer.cfg.touch)
                    mean[h] = layer.hands(torch.from_numpy(feats[h])[None])[0].numpy()
            kk = start + k
            fut = np.arange(kk + 1, kk + 1 + keys.PREDICT_FRAMES)
            truth = cen_all[fut] - cen_all[kk][None]  # (36, 2, 2)
            rows["tokens"].append(tap.tokens[0].half().numpy())
            n_obs = (k // keys.TEMPORAL_GROUP + 1) * tap.grid[1] * tap.grid[2]
            rows["inputs"].append(tap.inputs[0, :n_obs].half().numpy())
            rows["mean"].append(mean)
            rows["move"].append(fc.hands.numpy())
            rows["error"].append(fc.hand_error.numpy())
            rows["truth"].append(truth.transpose(1, 0, 2).astype(np.float32))
            rows["truth_ok"].append((ok_all[fut] & ok_all[kk][None]).T)
            rows["hand_ok"].append(ok[k].copy())
            rows["features"].append(np.concatenate([cen[k], ok[k, :, None]], -1).astype(np.float32))
            rows["episode"].append(e_i * args.parts + args.part)
            rows["k"].append(kk)
        print(f"{path.name}: {len(rows['k'])} windows, {time.time() - t0:.0f} s", flush=True)
    np.savez(args.out, grid=np.array(tap.grid), **{n: np.stack(v) for n, v in rows.items()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

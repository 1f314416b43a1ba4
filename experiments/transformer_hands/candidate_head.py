"""The hand head with object candidates among its features, against the same head without, at
the head's own data scale.

    python -m experiments.transformer_hands.candidate_head --episodes 300 --seed 400 --work WORK/cand

A fresh synthetic corpus (with video) gives every window ending at K (stride 3) of every
episode; 90 % of the episodes train, 10 % are held out. Both heads are an MLP like the motion
layer's hand head (two hidden layers of 256; AdamW with a cosine schedule, batch 512; the same
steps and seed for both, but not its zero-initialised output or its spread head) on the motion
layer's own windows (``dtwm_data.motion_features.hand_windows``); one also reads
``candidates.hand_candidates`` of frame K's saturation map (the three blobs nearest the hand).
Prints each head's held-out mean Euclidean error (px at 320 x 432) with an episode-bootstrap
interval of the difference.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from dtwm_data import keys
from dtwm_model.inference.motion import MotionConfig

from .candidates import hand_candidates
from .fit import PX, episode_ci
from .saturation import MAP_HW

HISTORY = MotionConfig().history


def episode_windows(path: Path, stride: int):
    """Features, candidates, targets, mask of one episode's windows (hands detected at K): the
    motion layer's own windows (``hand_windows``), with frame K's candidates beside them."""
    import cv2

    from dtwm_data.episode import read_episode
    from dtwm_data.joints import fill_gaps
    from dtwm_data.motion_features import hand_windows, stream_from_arrays

    ep = read_episode(path, check_video=False, load_raw=False)
    joints, valid = fill_gaps(ep.joints, ep.joints_valid, keys.MAX_INTERP_GAP)
    s = stream_from_arrays(joints, valid, ep.pressure, detected=ep.joints_valid)
    maps = np.stack([cv2.resize((f.max(-1).astype(np.float32) - f.min(-1)) / 255.0, MAP_HW[::-1],
                                interpolation=cv2.INTER_AREA) for f in ep.iter_frames()])
    x, y, m, index = hand_windows([s], HISTORY, keys.PREDICT_FRAMES, True, stride=stride, with_index=True)
    _, k, h = index.T
    c = hand_candidates(maps, k, s.centroids[k, h])
    return list(x), list(c), list(y), list(m)


def fit(x, y, m, steps: int, seed: int = 0, batch: int = 512, lr: float = 1e-3) -> torch.nn.Module:
    torch.manual_seed(seed)
    mean, std = x.mean(0), x.std(0) + 1e-3
    net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], 256), torch.nn.GELU(), torch.nn.Linear(256, 256),
                              torch.nn.GELU(), torch.nn.Linear(256, keys.PREDICT_FRAMES * 2))
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=0.01)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
    g = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        i = torch.randint(0, len(x), (batch,), generator=g)
        pred = net((x[i] - mean) / std).view(-1, keys.PREDICT_FRAMES, 2)
        loss = (((pred - y[i]) * 10) ** 2 * m[i, :, None]).sum() / m[i].sum().clamp_min(1.0)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
    net.eval()
    return lambda z: net((z - mean) / std).view(-1, keys.PREDICT_FRAMES, 2)


def main(argv=None) -> int:
    from dtwm_data.episode import find_episodes
    from dtwm_data.synth import synthesize_corpus

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=300)
    p.add_argument("--seed", type=int, default=400)
    p.add_argument("--work", type=Path, required=True)
    p.add_argument("--steps", type=int, default=4000)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    corpus = args.work / "corpus"
    if not corpus.is_dir():
        synthesize_corpus(corpus, episodes=args.episodes, seed=args.seed)
    t0 = time.time()
    parts = {"x": [], "c": [], "y": [], "m": [], "e": []}
    for e, path in enumerate(find_episodes(corpus)):
        xs, cs, ys, ms = episode_windows(path, stride=3)
        for name, v in zip("xcym", (xs, cs, ys, ms)):
            parts[name] += v
        parts["e"] += [e] * len(xs)
    x, c, y, m, ep = (torch.from_numpy(np.asarray(parts[n], np.float32)) for n in "xcyme")
    print(f"{len(x)} hand windows of {int(ep.max()) + 1} episodes in {time.time() - t0:.0f} s", flush=True)
    held = (ep.long() % 10) == 0
    errs = {}
    for name, feats in (("head", x), ("head + candidates", torch.cat([x, c], 1))):
        model = fit(feats[~held], y[~held], m[~held], args.steps)
        with torch.no_grad():
            pred = model(feats[held]).numpy()
        e = np.sqrt((((pred - y[held].numpy()) * PX) ** 2).sum(-1))
        mm = m[held].numpy()
        errs[name] = (e * mm).sum(1) / np.maximum(mm.sum(1), 1)
        print(f"{name:20s} held-out {errs[name].mean():.3f} px", flush=True)
    keep = m[held].numpy().any(1)
    d = errs["head + candidates"][keep] - errs["head"][keep]
    mean, lo, hi = episode_ci(d, ep[held].numpy()[keep])
    print(f"candidates - head: {mean:+.3f} px [{lo:+.3f}, {hi:+.3f}] ({int(held.sum())} held-out windows, "
          f"{len(np.unique(ep[held].numpy()))} episodes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

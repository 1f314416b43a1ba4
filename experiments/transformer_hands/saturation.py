"""What a plain vision feature gives: the hand head corrected from frame K's colour saturation.

    python -m experiments.transformer_hands.saturation --train-corpus WORK/train \
        --train WORK/train_0.npz WORK/train_1.npz --val-corpus WORK/val --val WORK/val_0.npz WORK/val_1.npz

The synthetic objects are saturated colours on duller scenes, so a saturation map shows where
they lie. Per hand, a crop of frame K's map centred on the hand (half the frame each way) goes
through a small CNN, beside the head's forecast, to a correction of the head's mean (the same
target and scoring as ``fit.py``). This is not the transformer: it asks whether the frames hold
a correction a model can learn from this much data, where the readouts of ``fit.py`` found none.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from .fit import column_correction, corpus_args, errors_px, load, samples, train_epochs

MAP_HW = (48, 64)


def saturation_maps(corpus: Path, episode: np.ndarray, k: np.ndarray) -> np.ndarray:
    """(N, 48, 64) float32 saturation (max - min of RGB, / 255) of frame K of each window."""
    import cv2

    from dtwm_data.episode import find_episodes, read_episode

    paths = find_episodes(corpus)
    out = np.zeros((len(k), *MAP_HW), np.float32)
    for e in np.unique(episode):
        ep = read_episode(paths[e], check_video=False, load_raw=False)
        want = {int(kk): np.flatnonzero((episode == e) & (k == kk)) for kk in np.unique(k[episode == e])}
        for f, frame in enumerate(ep.iter_frames()):
            if f in want:
                sat = (frame.max(-1).astype(np.float32) - frame.min(-1)) / 255.0
                out[want[f]] = cv2.resize(sat, MAP_HW[::-1], interpolation=cv2.INTER_AREA)
    return out


def hand_crops(maps: np.ndarray, w: np.ndarray, cen: np.ndarray) -> np.ndarray:
    """(N, 48, 64) crops of each sample's map centred on its hand (zero outside the frame)."""
    h, wd = MAP_HW
    pad = np.pad(maps, ((0, 0), (h // 2, h // 2), (wd // 2, wd // 2)))
    out = np.zeros((len(w), h, wd), np.float32)
    for i, (wi, c) in enumerate(zip(w, cen)):
        y, x = int(round(c[0] * h)), int(round(c[1] * wd))
        y, x = min(max(y, 0), h), min(max(x, 0), wd)
        out[i] = pad[wi, y:y + h, x:x + wd]
    return out


class SaturationReadout(torch.nn.Module):
    def __init__(self, horizon: int = 36):
        super().__init__()
        self.horizon = horizon
        c = torch.nn.Conv2d
        self.cnn = torch.nn.Sequential(c(1, 16, 5, 2, 2), torch.nn.GELU(), c(16, 32, 3, 2, 1), torch.nn.GELU(),
                                       c(32, 32, 3, 2, 1), torch.nn.GELU(), torch.nn.Flatten())
        feat = 32 * 6 * 8
        self.out = torch.nn.Sequential(torch.nn.Linear(feat + 18 + 4, 256), torch.nn.GELU(),
                                       torch.nn.Linear(256, horizon * 2))
        torch.nn.init.zeros_(self.out[-1].weight)
        torch.nn.init.zeros_(self.out[-1].bias)

    def forward(self, crop, hand, cen, mean):
        side = torch.nn.functional.one_hot(hand.long(), 2).float()
        z = torch.cat([self.cnn(crop[:, None]), (mean[:, 3::4] * 10).flatten(1), side, cen], -1)
        return self.out(z).view(-1, self.horizon, 2) * 0.1


def main(argv=None) -> int:
    p = corpus_args(__doc__)
    p.add_argument("--epochs", type=int, default=12)
    args = p.parse_args(argv)
    torch.manual_seed(0)
    sets = []
    for corpus, files in ((args.train_corpus, args.train), (args.val_corpus, args.val)):
        d = load(files)
        s = samples(d)
        t0 = time.time()
        cache = Path(files[0]).with_suffix(".maps.npy")
        if cache.is_file():
            maps = np.load(cache)
        else:
            maps = saturation_maps(corpus, d["episode"], d["k"])
            np.save(cache, maps)
        s["crop"] = hand_crops(maps, s["w"], s["cen"])
        sets.append(s)
        print(f"{corpus}: {len(s['w'])} hand windows, maps in {time.time() - t0:.0f} s", flush=True)
    s, v = sets
    model = SaturationReadout()
    history = train_epochs(model, column_correction(model, ("crop", "h", "cen", "mean")), s, v, args.epochs)
    best = int(np.argmin(history))
    base = errors_px(v["mean"], v["truth"], v["ok"], v["episode"])
    print(f"head mean {base['per'].mean():.3f} px; best epoch {best}: {history[best]:.3f} px "
          f"(chosen on this validation set)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

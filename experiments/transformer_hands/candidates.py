"""Object candidates from frame K's saturation: few numbers per hand, learnable from little data.

    python -m experiments.transformer_hands.candidates --train WORK/train_0.npz WORK/train_1.npz \
        --val WORK/val_0.npz WORK/val_1.npz

Uses the maps ``saturation.py`` cached beside the first feature file. The saturated blobs of the
map (connected components above ``LEVEL``) are the candidates; per hand, the ``NEAREST`` closest to
it give (dy, dx, area) relative to the hand, beside the head's forecast, to a small MLP that
corrects the head's mean (the target and scoring of ``fit.py``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from .fit import column_correction, errors_px, load, samples, train_epochs
from .saturation import MAP_HW

LEVEL = 0.45
NEAREST = 3


def candidates(sat: np.ndarray) -> np.ndarray:
    """(M, 3) centroid (y, x) normalised and area share of each saturated blob of one map."""
    import cv2

    n, _, stats, cents = cv2.connectedComponentsWithStats((sat > LEVEL).astype(np.uint8), connectivity=8)
    h, w = sat.shape
    rows = [(c[1] / h, c[0] / w, stats[i, cv2.CC_STAT_AREA] / (h * w)) for i, c in enumerate(cents) if i]
    return np.array(rows, np.float32).reshape(-1, 3)


def hand_candidates(maps: np.ndarray, w: np.ndarray, cen: np.ndarray) -> np.ndarray:
    """(N, NEAREST * 4) per sample: the nearest blobs' (dy, dx) * 10, area * 100, present."""
    per_map = {int(i): candidates(maps[i]) for i in np.unique(w)}
    out = np.zeros((len(w), NEAREST, 4), np.float32)
    for i, (wi, c) in enumerate(zip(w, cen)):
        cand = per_map[int(wi)]
        if not len(cand):
            continue
        rel = cand[:, :2] - c[None]
        order = np.argsort((rel ** 2).sum(1))[:NEAREST]
        out[i, :len(order)] = np.concatenate([rel[order] * 10, cand[order, 2:] * 100, np.ones((len(order), 1))], 1)
    return out.reshape(len(w), -1)


class CandidateReadout(torch.nn.Module):
    def __init__(self, horizon: int = 36, hidden: int = 128):
        super().__init__()
        self.horizon = horizon
        self.net = torch.nn.Sequential(torch.nn.Linear(NEAREST * 4 + 18 + 4, hidden), torch.nn.GELU(),
                                       torch.nn.Linear(hidden, hidden), torch.nn.GELU(),
                                       torch.nn.Linear(hidden, horizon * 2))
        torch.nn.init.zeros_(self.net[-1].weight)
        torch.nn.init.zeros_(self.net[-1].bias)

    def forward(self, cand, hand, cen, mean):
        side = torch.nn.functional.one_hot(hand.long(), 2).float()
        z = torch.cat([cand, (mean[:, 3::4] * 10).flatten(1), side, cen], -1)
        return self.net(z).view(-1, self.horizon, 2) * 0.1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--train", type=Path, nargs="+", required=True)
    p.add_argument("--val", type=Path, nargs="+", required=True)
    p.add_argument("--epochs", type=int, default=15)
    args = p.parse_args(argv)
    torch.manual_seed(0)
    sets = []
    for files in (args.train, args.val):
        d = load(files)
        s = samples(d)
        maps = np.load(Path(files[0]).with_suffix(".maps.npy"))
        assert maps.shape[1:] == MAP_HW
        s["cand"] = hand_candidates(maps, s["w"], s["cen"])
        sets.append(s)
    s, v = sets
    model = CandidateReadout()
    train_epochs(model, column_correction(model, ("cand", "h", "cen", "mean")), s, v, args.epochs)
    base = errors_px(v["mean"], v["truth"], v["ok"], v["episode"])
    print(f"head mean {base['per'].mean():.3f} px")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

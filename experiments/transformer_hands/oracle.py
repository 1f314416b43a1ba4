"""The ceiling of what the frames could tell the hand head: its forecast corrected from the true
grasp point.

    python -m experiments.transformer_hands.oracle --train-corpus WORK/train --train WORK/train_*.npz \
        --val-corpus WORK/val --val WORK/val_*.npz

In a window where the hand touches an object within the 36 predicted frames (and lets go of none),
the point it touches is where that object lies in frame K (it stands still until grasped), so a
forecaster that found the object in the frames could know it. A ridge regression of the head's
residual on the head's mean and that true point (relative to the hand at K), fitted on the
training windows of that kind, corrects them; every other window keeps the head's forecast. It
is an oracle (it is told which object and where the hand meets it), so it bounds the gain from
vision from above.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dtwm_data import keys

from .fit import corpus_args, errors_px, load, samples
from .where import classes


def grasp_points(corpus: Path, s: dict, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) true displacement to the grasp point and (N,) whether the window is a grasp window
    (``where.classes``; a release is touch's case, not vision's) with the hand seen at that frame."""
    cls, j = classes(corpus, s["episode"], s["h"], k)
    rows = np.arange(len(k))
    has = (cls == "grasp") & s["ok"][rows, np.maximum(j, 0)]
    point = np.where(has[:, None], s["truth"][rows, np.maximum(j, 0)], 0.0).astype(np.float32)
    return point, has


def design(s: dict, point: np.ndarray) -> np.ndarray:
    return np.concatenate([s["mean"].reshape(len(point), -1) * 10, point * 10, np.ones((len(point), 1))], 1)


def main(argv=None) -> int:
    p = corpus_args(__doc__)
    p.add_argument("--ridge", type=float, default=1.0)
    args = p.parse_args(argv)
    sets = []
    for corpus, files in ((args.train_corpus, args.train), (args.val_corpus, args.val)):
        d = load(files)
        s = samples(d)
        sets.append((s, *grasp_points(corpus, s, d["k"][s["w"]])))
    (s, pt, g), (v, pv, gv) = sets
    a = design(s, pt)[g]
    y = ((s["truth"] - s["mean"]) * 10 * s["ok"][..., None]).reshape(len(pt), -1)[g]
    coef = np.linalg.solve(a.T @ a + args.ridge * np.eye(a.shape[1]), a.T @ y)
    corr = np.zeros((len(pv), keys.PREDICT_FRAMES * 2), np.float32)
    corr[gv] = design(v, pv)[gv] @ coef
    pred = v["mean"] + corr.reshape(-1, keys.PREDICT_FRAMES, 2) / 10
    e = errors_px(pred, v["truth"], v["ok"], v["episode"])
    b = errors_px(v["mean"], v["truth"], v["ok"], v["episode"])
    keep = v["ok"].any(1)
    gk = gv[keep]
    print(f"{g.sum()} training grasp windows; validation: {gk.sum()} of {keep.sum()} hand windows")
    print(f"all windows:   head mean {b['per'].mean():.3f} px, with the true grasp point {e['per'].mean():.3f}")
    print(f"grasp windows: head mean {b['per'][gk].mean():.3f} px, with the true grasp point {e['per'][gk].mean():.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

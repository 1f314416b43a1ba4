"""Where the hand head's error lies: its mean Euclidean error by what the hand does next.

    python -m experiments.transformer_hands.where --corpus WORK/val --features WORK/val_0.npz WORK/val_1.npz

Each (window, hand) of ``extract.py``'s files is put in one class from the episode's recorded
events (``synth_events.json``): ``grasp`` (the hand touches an object within the 36 predicted
frames: a reach the frames could aim, since the object is in view), ``release`` (it lets go within
them: what touch foresees), else ``neither`` (idle, holding, or carrying: a carry starts at a
Poisson time). Prints the share of windows, the error of the held hand and of the head's mean.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from dtwm_data import keys

from .fit import errors_px, load, samples


def classes(corpus: Path, episode: np.ndarray, hand: np.ndarray, k: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Per sample its class (``release``, ``grasp`` or ``neither``) and, for a grasp, the offset
    of the first frame in contact among the predicted frames (-1 otherwise)."""
    from dtwm_data.episode import find_episodes
    from dtwm_data.synth_events import read_episode_events

    events = [read_episode_events(p) for p in find_episodes(corpus)]
    out = np.full(len(k), "neither", dtype=object)
    contact = np.full(len(k), -1, np.int64)
    for i, (e, h, kk) in enumerate(zip(episode, hand, k)):
        mine = [ev for ev in events[e] if ev["hand"] == keys.HANDS[h]]
        if any(kk < ev["frame"] <= kk + keys.PREDICT_FRAMES for ev in mine):
            out[i] = "release"
            continue
        for ev in mine:
            if kk < ev["contact"] <= kk + keys.PREDICT_FRAMES:
                out[i], contact[i] = "grasp", ev["contact"] - kk - 1
    return out, contact


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--corpus", type=Path, required=True)
    p.add_argument("--features", type=Path, nargs="+", required=True)
    args = p.parse_args(argv)
    d = load(args.features)
    s = samples(d)
    cls, _ = classes(args.corpus, s["episode"], s["h"], d["k"][s["w"]])
    held = errors_px(np.zeros_like(s["truth"]), s["truth"], s["ok"], s["episode"])
    head = errors_px(s["mean"], s["truth"], s["ok"], s["episode"])
    keep = s["ok"].any(1)
    cls = cls[keep]
    total = head["per"].sum()
    print(f"{'class':10s}{'share':>8s}{'held px':>10s}{'head px':>10s}{'share of head error':>22s}")
    for c in ("grasp", "release", "neither"):
        m = cls == c
        print(f"{c:10s}{m.mean():8.3f}{held['per'][m].mean():10.2f}{head['per'][m].mean():10.2f}"
              f"{head['per'][m].sum() / total:22.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``fill_behind``'s never-seen pixels: frame K kept (the ghost hand) against an inpaint, measured.

    nice -n 10 .venv/bin/python experiments/anchored_pilot/fill_benchmark.py --out docs/results/anchored_pilot \
        --work /tmp/anchor_pilot/work/heldout

The bundled default's motion layer alone (``world_model='motion'``: no transformer, so only the
fill differs), on the held-out clips of ``benchmarks/default_vs_trivial.py`` (seed 1, K = 12,
frames 13..48 at 320 x 432, its ``score``), with ``MotionConfig.fill_unseen`` 'frame_k' and
'inpaint' (OpenCV Telea); clip-paired differences inpaint - frame_k with 95% bootstrap
intervals. PSNR, SSIM and MSE are the ghost-free figures (a doubled hand costs them pixels);
the hand IoU and area ratio show what the ghost buys on the silhouette metrics. Writes
``fill_summary.json`` and ``fill_per_clip.csv``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

FILLS = ("frame_k", "inpaint")
METRICS = ("psnr", "ssim", "mse", "hand_iou", "hand_px_kcrop", "hand_area_ratio")


def main(argv=None) -> int:
    from default_vs_trivial import held_out_clips, score

    from dtwm_data import keys
    from dtwm_data.clip_window import window_from_clip
    from dtwm_eval.stats import paired_difference
    from dtwm_model.inference.predictor import Predictor

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--work", type=Path, required=True, help="held-out clip folder (made when missing)")
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--max-clips", type=int, default=20)
    args = p.parse_args(argv)
    store = held_out_clips(args.work, args.episodes, 1)
    predictor = Predictor.from_checkpoint(None, world_model="motion")
    base = predictor.motion_layer.cfg
    k, rows = keys.OBSERVED_K, []
    for clip_id in store.clip_ids[: args.max_clips]:
        s = store.load(clip_id)
        gt = np.asarray(s.video[k + 1:])
        window = window_from_clip(s, k)
        for fill in FILLS:
            predictor.motion_layer.cfg = dataclasses.replace(base, fill_unseen=fill)
            pred = predictor.predict(window, k, out_hw=gt.shape[1:3]).frames
            figures = score(pred, gt, s.centroids[k + 1:], s.centroid_valid[k + 1:], s.centroids[k],
                            s.centroid_valid[k])
            rows.append({"clip_id": clip_id, "fill": fill, **figures})
        print(clip_id, {r["fill"]: round(r["psnr"], 3) for r in rows[-2:]}, flush=True)
    by = {f: {r["clip_id"]: r for r in rows if r["fill"] == f} for f in FILLS}
    table = {"means": {f: {m: float(np.nanmean([r[m] for r in by[f].values()])) for m in METRICS} for f in FILLS},
             "inpaint-frame_k": {}}
    for m in METRICS:
        ci = paired_difference({c: float(r[m]) for c, r in by["inpaint"].items()},
                               {c: float(r[m]) for c, r in by["frame_k"].items()})
        table["inpaint-frame_k"][m] = {"mean": ci.mean, "low": ci.low, "high": ci.high, "n": ci.n}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "fill_summary.json").write_text(json.dumps(table, indent=1) + "\n")
    with open(args.out / "fill_per_clip.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["clip_id", "fill", *METRICS])
        w.writeheader()
        for r in rows:
            w.writerow({c: (round(r[c], 5) if isinstance(r[c], float) else r[c]) for c in w.fieldnames})
    for m, d in table["inpaint-frame_k"].items():
        print(f"{m:<16} frame_k {table['means']['frame_k'][m]:.4f}  inpaint {table['means']['inpaint'][m]:.4f}  "
              f"inpaint - frame_k {d['mean']:+.4f} [{d['low']:+.4f}, {d['high']:+.4f}] (n={d['n']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Secondary figures from the committed per-prediction scores of session 8 (not a gate):

1. the four online seeds at 144x192 pooled (240 predictions; predictions of one episode are not
   independent, so this interval is optimistic);
2. on seed 6, the same windows published at 144x192 and at 96x128: model(144x192) - model(96x128).

    python docs/results/default_model/session8/pool.py
"""
import csv
from pathlib import Path

import numpy as np

from dtwm_eval.stats import bootstrap_ci

HERE = Path(__file__).resolve().parent
METRICS = ("psnr", "ssim", "hand_iou", "hand_px_kcrop")


def rows(folder: str) -> dict[str, dict[str, float]]:
    with (HERE / folder / "per_clip.csv").open() as f:
        return {r["clip_id"]: {k: float(v) for k, v in r.items() if k != "clip_id"} for r in csv.DictReader(f)}


def show(label: str, diffs: dict[str, list[float]]) -> None:
    parts = []
    for m in METRICS:
        ci = bootstrap_ci(np.asarray(diffs[m]))
        parts.append(f"{m} {ci.mean:+.3f} [{ci.low:+.3f}, {ci.high:+.3f}]")
    print(f"{label} (n={len(diffs[METRICS[0]])}): " + ", ".join(parts))


pooled = {m: [] for m in METRICS}
for seed in (4, 5, 6, 7):
    for r in rows(f"online_seed{seed}").values():
        for m in METRICS:
            pooled[m].append(r[f"{m}_model"] - r[f"{m}_held"])
show("seeds 4-7 at 144x192, model - held", pooled)

big, small = rows("online_seed6"), rows("online_seed6_96x128")
shared = sorted(set(big) & set(small))
show("seed 6, 144x192 - 96x128, same windows",
     {m: [big[c][f"{m}_model"] - small[c][f"{m}_model"] for c in shared] for m in METRICS})

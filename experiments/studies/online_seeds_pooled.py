"""Online margins at 144x192 over every seed measured, with episode-clustered intervals.

    python experiments/studies/online_seeds_pooled.py
    python experiments/studies/online_seeds_pooled.py --root docs/results/default_model/world_v3/online

Reads ``<root>/seed{4..8}/per_clip.csv`` (default root
``docs/results/default_model/online_144x192``; each a run of
``benchmarks/online_vs_trivial.py`` at the 144x192 publish size). The predictions of one
episode share its scene and its hands, so they are not independent: the interval here
resamples whole episodes (6 per seed) with replacement, 10,000 times, and takes the 2.5 and
97.5 percentiles of the mean model - held margin. The per-prediction interval is printed beside
it for comparison.
"""

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from dtwm_eval.stats import bootstrap_ci

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from paired_scores import clustered_ci  # noqa: E402

ONLINE = Path(__file__).resolve().parents[2] / "docs" / "results" / "default_model" / "online_144x192"
SEEDS = (4, 5, 6, 7, 8)
METRICS = ("psnr", "ssim", "hand_iou", "hand_px_kcrop")  # the four gates; lower is better for px


def margins(root: Path = ONLINE) -> dict[tuple[int, str], dict[str, list[float]]]:
    """{(seed, episode): {metric: per-prediction model - held}} over ``root/seed<N>/per_clip.csv``."""
    out: dict = defaultdict(lambda: defaultdict(list))
    for seed in SEEDS:
        path = root / f"seed{seed}" / "per_clip.csv"
        if not path.is_file():
            continue
        with path.open() as f:
            for r in csv.DictReader(f):
                episode = r["clip_id"].split("@")[0]
                for m in METRICS:
                    out[(seed, episode)][m].append(float(r[f"{m}_model"]) - float(r[f"{m}_held"]))
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", type=Path, default=ONLINE, help="folder holding seed4/ .. seed8/")
    data = margins(p.parse_args(argv).root)
    seeds = sorted({s for s, _ in data})
    print(f"seeds {seeds}, {len(data)} episodes, "
          f"{sum(len(v[METRICS[0]]) for v in data.values())} predictions; model - held at 144x192")
    for m in METRICS:
        groups = [v[m] for v in data.values()]
        mean, lo, hi = clustered_ci(groups)
        flat = bootstrap_ci(np.concatenate([np.asarray(g) for g in groups]))
        print(f"  {m:14s} {mean:+.3f}  episode-clustered [{lo:+.3f}, {hi:+.3f}]"
              f"  per-prediction [{flat.low:+.3f}, {flat.high:+.3f}]")


if __name__ == "__main__":
    main()

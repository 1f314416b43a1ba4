"""The seed-level view of the main comparisons: each run's clip mean of A − B, and over the seeds
their mean with a t interval (the clip-paired intervals of claims.md hold the seeds fixed).

    .venv/bin/python docs/results/synthetic_v2/followup/per_seed.py [RESULTS] > docs/results/synthetic_v2/followup/per_seed.md
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
from scipy import stats

from dtwm_eval.scores import ScoreTable

HERE = Path(__file__).resolve().parents[1]
METRICS = (("hand_iou", 1), ("hand_track_px", -1), ("release_timing_agree", 1), ("psnr", 1), ("ssim", 1),
           ("lpips_random_backbone", -1), ("lpips_hand_random_backbone", -1))
PAIRS = (("dtwm", "control"), ("pathway_off", "dtwm"), ("pathway_off", "control"), ("touchworld", "dtwm"),
         ("vtwm", "dtwm"), ("feelworld", "dtwm"), ("taxel_contact", "dtwm"), ("contact_bit", "taxel_contact"),
         ("contact_bit", "control"))


def run_means(table: ScoreTable, model: str, metric: str, ids: set[str] | None) -> dict[str, float]:
    out = {}
    for (clip, run), v in table.values(metric, model).items():
        if np.isfinite(v) and (ids is None or clip in ids):
            out.setdefault(run, []).append(v)
    return {r: float(np.mean(v)) for r, v in out.items()}


def main() -> int:
    here = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE
    table = ScoreTable.read(sorted((here / "scores").glob("*_run*.csv")))
    with (here / "strata.csv").open() as f:
        strata = {r["clip_id"]: r["stratum"] for r in csv.DictReader(f)}
    subsets = {"all clips": None, "touch-relevant": {c for c, s in strata.items() if s == "touch_relevant"}}
    print("| A − B | clips | metric | per seed (run 1, 2, ...) | mean over seeds [95% t interval] | seeds |")
    print("| --- | --- | --- | --- | --- | --- |")
    for a, b in PAIRS:
        if a not in table.models() or b not in table.models():
            continue
        for name, ids in subsets.items():
            for m, _ in METRICS:
                ra, rb = run_means(table, a, m, ids), run_means(table, b, m, ids)
                runs = sorted(set(ra) & set(rb), key=int)
                d = np.array([ra[r] - rb[r] for r in runs])
                if len(d) >= 2:
                    h = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))
                    ci = f"{d.mean():+.4f} [{d.mean() - h:+.4f}, {d.mean() + h:+.4f}]"
                else:
                    ci = f"{d.mean():+.4f} (one seed)"
                cells = ", ".join(f"{x:+.4f}" for x in d)
                print(f"| {a} − {b} | {name} | {m} | {cells} | {ci} | {len(d)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

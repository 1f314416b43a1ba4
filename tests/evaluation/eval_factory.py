"""Score rows with known means for the table tests (imported by tests/evaluation)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

PAPER_RUNS = {  # table 'Individual runs', held-out episodes: control and DTWM, three runs each
    "vision_only": [0.5281, 0.4677, 0.4758],
    "dtwm": [0.4777, 0.4571, 0.4612],
}

SPLIT = "heldout_episodes"
"""The split name of the evaluation tests' clip cache (``conftest.clip_cache``)."""

SMALL_SCORE = {"score_hw": [64, 96], "hand": {"crop_size": 24}, "hand_crop_size": 64}
"""A ScoreConfig (JSON) for the ``dtwm eval`` command tests: LPIPS and LPIPS_hand at the clip
cache's ``score.json`` size (160x216, 128 px hand crops) were most of their CPU, and what they
check (sharding, resume, sizes, rows) does not depend on the scoring size."""


def small_score_config(folder: Path) -> Path:
    """``SMALL_SCORE`` written as ``folder/score.json``, for ``dtwm eval --score-config``."""
    path = folder / "score.json"
    path.write_text(json.dumps(SMALL_SCORE))
    return path


def make_rows(n_clips: int = 40, seed: int = 0) -> list[dict]:
    """Score rows of several models and splits with known per-run means (LPIPS columns use the
    random-backbone names, as everything scored in these tests does)."""
    rng = np.random.default_rng(seed)
    offsets = rng.normal(0, 0.03, n_clips)
    offsets -= offsets.mean()  # per-run means come out exactly as set
    others = {"touchworld": 0.05, "vt_wm": 0.01, "feelworld": 0.03, "dtwm_gate_zero": -0.005,
              "contact_bit": 0.004, "per_taxel_contact": -0.008}
    rows = []
    for split in ("heldout_episodes", "session_heldout_id", "session_heldout_ood"):
        runs = dict(PAPER_RUNS) if split == "heldout_episodes" else {
            "vision_only": [0.49], "dtwm": [0.47], **{m: [0.49 + d] for m, d in others.items()}}
        for model, means in runs.items():
            for r, mean in enumerate(means, start=1):
                for i in range(n_clips):
                    v = mean + offsets[i]
                    row = {"clip_id": f"{split}/{i:03d}", "split": split, "model": model, "run": str(r),
                           "frame_start": 13.0, "frame_stop": 49.0, "lpips_backbone": "random",
                           "lpips_random_backbone": v, "lpips_w8_random_backbone": 0.55 * v,
                           "lpips_w16_random_backbone": 0.73 * v, "lpips_w24_random_backbone": 0.87 * v,
                           "lpips_hand_random_backbone": 0.75 * v if i % 10 else float("nan"),
                           "psnr": 20 - 10 * v, "ssim": 1 - v, "hand_iou": 1 - v, "hand_centroid_px": 40 * v,
                           "hand_area_ratio": 2 * v, "hand_dtw_px": 20 * v, "flow_dir": 0.5 - v,
                           "flow_mag_ratio": 2 - 2 * v, "sharpness_ratio": 0.6 - v,
                           "psnr_matched": 21 - 10 * v, "psnr_bothblur": 22 - 10 * v, "contrast_diff": -10 * v,
                           "saturation_diff": -20 * v, "brightness_diff": -v}
                    for s in (1, 2, 3):
                        row[f"psnr_blur{s}"] = row["psnr"] + 0.1 * s
                        row[f"ssim_blur{s}"] = row["ssim"] + 0.01 * s
                        row[f"lpips_blur{s}_random_backbone"] = v + 0.05 * s
                    rows.append(row)
    return rows

"""How much of the motion oracle's margin over the held frame the default realises, offline.

    python benchmarks/oracle_share.py --seed 12 --episodes 10 --max-clips 48 --out docs/results/oracle_share/seed12

The oracle is the motion layer's composite with the true future moves: each hand moved whole
by its true displacement from frame K (its skeleton track, ``dtwm_data.motion_features.
hand_tracks``, the hand head's target), and the background by the camera's true shift from
frame K (measured on the true frames as the layer measures the past, ``phase_shifts``). It
fills behind the hands as the default does, and blends in no transformer frames. It is the
ceiling of a forecast that moves frame K's pixels (#26: "at least 35 % of the oracle's hand-IoU
margin and 55 % of its hand-position margin").

Every clip is scored three ways with ``default_vs_trivial``'s estimators: the default, the
oracle and the held frame. Prints each metric's margins over the held frame and the default's
share of the oracle's margin, (default - held) / (oracle - held), with a 95 % interval from
resampling clips (10,000 times) for the ratio of the two means.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from default_vs_trivial import METRICS, add_held_out_args, evaluate, held_out_clips  # noqa: E402

from dtwm_data import keys  # noqa: E402

SHARE_METRICS = ("hand_iou", "hand_px_kcrop", "psnr", "ssim")


def true_moves(sample, k: int, horizon: int) -> torch.Tensor:
    """(2, horizon, 2) each hand's true normalised (dy, dx) from frame K; a frame where the hand
    is not tracked keeps the last known move (zero before any, or when K itself is untracked)."""
    from dtwm_data.motion_features import hand_tracks

    cen, ok = hand_tracks(np.asarray(sample.joints), np.asarray(sample.joints_valid))
    out = np.zeros((2, horizon, 2), np.float32)
    for h in range(2):
        if not ok[k, h]:
            continue
        last = np.zeros(2)
        for j in range(horizon):
            f = k + 1 + j
            if f < len(ok) and ok[f, h]:
                last = cen[f, h] - cen[k, h]
            out[h, j] = last
    return torch.from_numpy(out)


def true_camera(layer, frames: np.ndarray, k: int, horizon: int) -> torch.Tensor:
    """(horizon, 2) the camera's shift of each true frame after K relative to K, measured as the
    layer measures the past (its grey frames, its outlier repair)."""
    from dtwm_model.inference.motion import measure_grey, phase_shifts, repair_outliers

    g = measure_grey(frames[k:k + 1 + horizon], layer.cfg, frames.shape[1:3])
    return repair_outliers(phase_shifts(g, 0, range(1, len(g))), 0, layer.cfg.camera_repair)


def oracle_frames(predictor, sample, k: int, hw) -> np.ndarray:
    """(36, H, W, 3) uint8: the motion composite at ``hw`` with the true moves."""
    from dtwm_data.clip_window import window_from_clip
    from dtwm_model.inference.anchoring import composite, motion_forecast
    from dtwm_model.network.inputs import to_uint8

    layer = predictor.motion_layer
    n = keys.PREDICT_FRAMES
    fc = motion_forecast(layer, window_from_clip(sample, k), k, tuple(hw))
    fc = dataclasses.replace(fc, hands=true_moves(sample, k, layer.cfg.horizon),
                             camera=true_camera(layer, np.asarray(sample.video), k, layer.cfg.horizon),
                             spread=torch.zeros(layer.cfg.horizon, 2))
    return to_uint8(composite(layer, fc, k, n))


def ratio_ci(model: np.ndarray, oracle: np.ndarray, held: np.ndarray, n_boot: int = 10_000,
             seed: int = 0) -> tuple[float, float, float]:
    """(default - held) / (oracle - held) of the means, and its 95 % clip-bootstrap interval."""
    rng = np.random.default_rng(seed)
    a, b = model - held, oracle - held
    idx = rng.integers(0, len(a), (n_boot, len(a)))
    boot = a[idx].mean(1) / b[idx].mean(1)
    return float(a.mean() / b.mean()), float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def shares(rows: list[dict]) -> dict[str, dict]:
    out = {}
    for m in METRICS:
        cols = {c: np.array([r[c][m] for r in rows], np.float64) for c in ("model", "oracle", "trivial")}
        keep = np.all([np.isfinite(v) for v in cols.values()], axis=0)
        cols = {c: v[keep] for c, v in cols.items()}
        entry = {"n": int(keep.sum()), **{c: float(v.mean()) for c, v in cols.items()},
                 "model_margin": float((cols["model"] - cols["trivial"]).mean()),
                 "oracle_margin": float((cols["oracle"] - cols["trivial"]).mean())}
        if m in SHARE_METRICS:
            entry["share"], entry["share_low"], entry["share_high"] = ratio_ci(
                cols["model"], cols["oracle"], cols["trivial"])
        out[m] = entry
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_held_out_args(p)
    p.add_argument("--work", type=Path, default=None, help="corpus / clip folder (default: temporary)")
    p.add_argument("--out", type=Path, default=None, help="write per_clip.json and summary.json here")
    args = p.parse_args(argv)
    from dtwm_model.inference.predictor import Predictor

    predictor = Predictor.from_checkpoint(args.checkpoint)
    if predictor.motion_layer is None:
        raise SystemExit(f"{args.checkpoint or 'the bundled default'}: no motion layer, so no oracle")
    with tempfile.TemporaryDirectory() as tmp:
        store = held_out_clips(args.work or Path(tmp), args.episodes, args.seed)
        rows = evaluate(predictor, store, args.max_clips, others={"oracle": oracle_frames})
    table = shares(rows)
    print(f"{len(rows)} clips of seed {args.seed}: margin over the held frame, and the default's share "
          f"of the oracle's [95%]")
    for m in SHARE_METRICS:
        e = table[m]
        print(f"  {m:<14} default {e['model_margin']:+8.3f}  oracle {e['oracle_margin']:+8.3f}  share "
              f"{e['share']:6.1%} [{e['share_low']:.1%}, {e['share_high']:.1%}]")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "per_clip.json").write_text(json.dumps(rows, indent=1))
        meta = {"checkpoint": str(args.checkpoint or "bundled"), "seed": args.seed, "episodes": args.episodes,
                "clips": len(rows)}
        (args.out / "summary.json").write_text(json.dumps({**meta, "metrics": table}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

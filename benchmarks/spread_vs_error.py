"""Does the model's own sample spread predict its error? And what does a sample cost?

    python benchmarks/spread_vs_error.py                                # bundled default
    python benchmarks/spread_vs_error.py --samples 4 --steps 1 8 --out docs/results/spread

On the held-out clips of ``default_vs_trivial.py`` (fresh synthetic corpus, seed 1, the same
arguments), each window is predicted with S samples (``--samples``, different initial noise,
one batched forward per step: ``Predictor.predict(num_samples=S)``), exactly as the node does
with ``num_samples`` S: at the model resolution, the first sample being the published
prediction. Per window:

* spread (``dtwm_eval.spread``): the mean per-pixel standard deviation over the samples
  (grey levels) and per hand the RMS distance of the samples' tracked positions from their
  mean (px at the model resolution; the tracker the node publishes positions with);
* realised error of the published sample against the ground truth, scored as the node's
  self-evaluation scores (``dtwm_eval.online_scores.forecast_scores`` at 320 x 432): pixel
  MSE, and per hand the position error from the frame-K position (``hand_track_px``); and,
  as a control, the MSE of holding frame K (how much the window's scene changes).

Prints, per sampler setting (``--steps``; the checkpoint's own is 1, the mean prediction), the
Spearman correlation of spread and error (pixel; per hand over the windows where the hand is
visible at K) with a percentile-bootstrap 95% interval over windows (``scipy.stats.bootstrap``,
paired), and seconds per prediction as a function of S (``--cost-samples``, median of
``--repeats`` runs on one window, after a warm-up). ``--out`` writes ``summary.json``,
``per_window.csv`` and ``README.md``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from default_vs_trivial import add_held_out_args, held_out_clips  # noqa: E402

from dtwm_data import keys  # noqa: E402

PAIRS = (("pixel", "spread/pixel", "mse"), ("pixel_vs_held", "spread/pixel", "held_mse")) + tuple(
    (hand, f"spread/{hand}/position_px", f"{hand}/hand_track_px") for hand in keys.HANDS)
"""(name, spread column, error column). ``pixel_vs_held``: the spread against the error of
holding frame K, i.e. how much the scene changes; a spread that correlates with that as much as
with the model's own error says "this window moves", not "this prediction is unsure"."""


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_held_out_args(p)
    p.add_argument("--samples", type=int, default=4, help="samples per window for the spread")
    p.add_argument("--steps", type=int, nargs="+", default=[1, 8],
                   help="sampler settings (denoising steps) to measure")
    p.add_argument("--cost-samples", type=int, nargs="+", default=[1, 2, 4, 8])
    p.add_argument("--repeats", type=int, default=3, help="timed runs per S")
    p.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples")
    p.add_argument("--work", type=Path, default=None, help="corpus / clip folder")
    p.add_argument("--out", type=Path, default=None)
    return p.parse_args(argv)


def window_rows(predictor, store, max_clips: int, samples: int, seed: int = 0) -> list[dict]:
    """Spread and realised error of every held-out window."""
    import torch

    from dtwm_data.clip_window import window_from_clip
    from dtwm_data.video_io import resize_frames
    from dtwm_eval.online_scores import forecast_scores
    from dtwm_eval.spread import sample_tracks, summary

    k, rows = keys.OBSERVED_K, []
    for i, clip_id in enumerate(store.clip_ids[:max_clips]):
        s = store.load(clip_id)
        gt = np.asarray(s.video[k + 1:])
        gen = torch.Generator().manual_seed(seed + i)
        out = predictor.predict(window_from_clip(s, k), k, generator=gen, num_samples=samples)
        start, start_ok = s.centroids[k], s.centroid_valid[k]
        cen, vis = sample_tracks(out.samples, start, start_ok)
        pred = resize_frames(out.frames, gt.shape[1:3], "bilinear")
        err = forecast_scores(pred, gt, s.centroids[k + 1:], s.centroid_valid[k + 1:], start,
                              start_ok)
        err["mse"] = float(np.mean((pred.astype(np.float64) - gt) ** 2))
        err["held_mse"] = float(np.mean((np.asarray(s.video[k], np.float64)[None] - gt) ** 2))
        rows.append({"clip_id": clip_id, **summary(out.samples, cen, vis), **err})
    return rows


def spearman_ci(x, y, resamples: int) -> dict:
    from scipy.stats import bootstrap, spearmanr

    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 4 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return {"rho": float("nan"), "low": float("nan"), "high": float("nan"), "n": int(len(x)),
                "note": "spread or error constant (or fewer than 4 windows): no correlation"}
    rho = float(spearmanr(x, y).statistic)
    res = bootstrap((x, y), lambda a, b: spearmanr(a, b).statistic, paired=True,
                    vectorized=False, n_resamples=resamples, method="percentile",
                    random_state=np.random.default_rng(0))
    ci = res.confidence_interval
    return {"rho": rho, "low": float(ci.low), "high": float(ci.high), "n": int(len(x))}


def cost(predictor, store, sample_counts, repeats: int) -> dict[int, float]:
    """Median seconds per prediction (one window) for each S."""
    import torch

    from dtwm_data.clip_window import window_from_clip

    window = window_from_clip(store.load(store.clip_ids[0]), keys.OBSERVED_K)
    predictor.predict(window, num_samples=max(sample_counts))  # warm-up
    out = {}
    for n in sample_counts:
        times = []
        for r in range(repeats):
            t = time.perf_counter()
            predictor.predict(window, generator=torch.Generator().manual_seed(r), num_samples=n)
            times.append(time.perf_counter() - t)
        out[n] = float(np.median(times))
    return out


def measure(args, store, steps: int) -> dict:
    from dtwm_model.inference.predictor import Predictor

    predictor = Predictor.from_checkpoint(args.checkpoint, num_inference_steps=steps)
    rows = window_rows(predictor, store, args.max_clips, args.samples)
    corr = {name: spearman_ci([r[a] for r in rows], [r[b] for r in rows], args.resamples)
            for name, a, b in PAIRS}
    spread = {a: float(np.nanmean([r[a] for r in rows])) for _, a, _ in PAIRS}
    return {"steps": steps, "rows": rows, "correlation": corr, "mean_spread": spread,
            "seconds": cost(predictor, store, args.cost_samples, args.repeats)}


def report(result: dict) -> str:
    lines = [f"steps {result['steps']}: mean spread " + ", ".join(
        f"{k} {v:.3f}" for k, v in result["mean_spread"].items())]
    for name, c in result["correlation"].items():
        what = {"pixel": "pixel spread vs MSE", "pixel_vs_held": "pixel spread vs held-frame MSE"
                }.get(name, f"{name} position spread vs hand_track_px")
        if not np.isfinite(c["rho"]):
            verdict = c.get("note", "")
        elif not np.isfinite(c["low"]):
            verdict = "interval undefined (too few distinct resamples)"
        else:
            verdict = "predicts error" if c["low"] > 0 else "does NOT predict error (CI includes 0)"
        lines.append(f"  {what:<44} Spearman {c['rho']:+.3f} [{c['low']:+.3f}, {c['high']:+.3f}]"
                     f" n={c['n']}  {verdict}")
    lines.append("  seconds per prediction by S: " + ", ".join(
        f"S={n}: {s:.2f}" for n, s in result["seconds"].items()))
    return "\n".join(lines)


def write(out: Path, results: list[dict], meta: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    summary = {**meta, "settings": [{k: v for k, v in r.items() if k != "rows"} for r in results]}
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    with (out / "per_window.csv").open("w", newline="") as f:
        cols = ["steps", "clip_id"] + sorted(k for k in results[0]["rows"][0] if k != "clip_id")
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in results:
            for row in r["rows"]:
                w.writerow({"steps": r["steps"], **row})
    text = "\n\n".join(report(r) for r in results)
    (out / "README.md").write_text(
        "# Sample spread against realised error\n\n`python benchmarks/spread_vs_error.py "
        + " ".join(meta["argv"]) + "`\n\n```\n" + text + "\n```\n")


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.samples < 2:
        raise SystemExit("--samples must be >= 2 (one sample has no spread)")
    results = []
    with tempfile.TemporaryDirectory(prefix="dtwm_spread_") as tmp:
        store = held_out_clips(args.work or Path(tmp), args.episodes, args.seed)
        print(f"{min(len(store), args.max_clips)} held-out windows (synthetic seed {args.seed}), "
              f"{args.samples} samples each", flush=True)
        for steps in args.steps:
            results.append(measure(args, store, steps))
            print(report(results[-1]), flush=True)
    if args.out:
        write(args.out, results, {"argv": sys.argv[1:] if argv is None else list(argv),
                                  "checkpoint": str(args.checkpoint or "bundled"),
                                  "seed": args.seed, "samples": args.samples})
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A SHORT pilot of the motion-anchored tiny transformer (issue #26): can the design carry skill?

    nice -n 10 .venv/bin/python experiments/anchored_pilot/run_pilot.py --out docs/results/anchored_pilot \
        --work /tmp/anchor_pilot --train-minutes 12

1. A small synthetic training corpus (seed 0, ``--episodes``), its clips and statistics
   (``train_default.prepare_clips``).
2. The motion layer first: the bundled default's (hand head on 600 video-free episodes, camera
   forecast on the default's seed-0 clips) copied into the new checkpoint, so every training
   sample's reference is the composite that layer gives (``dtwm_model.inference.anchoring``).
3. A fresh tiny transformer (the preset with ``anchor='motion'`` and ``motion_inputs``, zero output layer, the motion
   code into the pathway) trained for ``--train-minutes`` of wall time, EMA 0.99 (the preset's
   0.999 would leave a run this short mostly at its zero initialisation).
4. Held-out clips (seed 1, the protocol of ``benchmarks/default_vs_trivial.py``, K = 12, frames
   13..48 at 320 x 432, its ``score``): ``full``, ``motion`` and ``held`` (``world_model``) of
   the same checkpoint on the same clips, clip-paired differences with 95% bootstrap intervals
   (``dtwm_eval.stats.paired_difference``).

Writes ``summary.json``, ``summary.md`` and ``per_clip.csv`` (one row per clip and world model)
into ``--out``. Short by design: the 5-seed retraining and comparison are the integrator's.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

WORLD_MODELS = ("full", "motion", "held")
PAIRS = (("full", "motion"), ("full", "held"), ("motion", "held"))
METRICS = ("psnr", "ssim", "hand_iou", "hand_px_kcrop", "hand_px", "hand_area_ratio", "mse")
LOWER = {"hand_px", "hand_px_kcrop", "mse"}


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--work", type=Path, required=True)
    p.add_argument("--episodes", type=int, default=10, help="training episodes (seed 0)")
    p.add_argument("--train-minutes", type=float, default=12.0)
    p.add_argument("--eval-episodes", type=int, default=6, help="held-out episodes (seed 1)")
    p.add_argument("--max-clips", type=int, default=24)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--loss", default=None, help="TrainConfig.loss (default: the preset's)")
    p.add_argument("--reuse", action="store_true", help="reuse the training clips already under --work")
    return p.parse_args(argv)


def train(args, clips: Path, ckpt: Path) -> dict:
    from dtwm_model.checkpoint import MOTION_CONFIG, MOTION_FILE, TRAINING_DIR, bundled_checkpoint
    from dtwm_model.training.build import TrainOptions, build_trainer, resolve_config

    ckpt.mkdir(parents=True, exist_ok=True)
    for name in (MOTION_CONFIG, MOTION_FILE):  # the motion layer first
        shutil.copy2(bundled_checkpoint() / name, ckpt / name)
    ns = TrainOptions(config="tiny", clips=clips, out=ckpt, split="all", steps=100_000, batch_size=4,
                      seed=args.seed, log_every=25, save_every=100_000, no_progress=True)
    cfg = resolve_config(ns)
    # the tiny preset holds frame K since the pilot: the pilot's model is the preset anchored on motion
    cfg.model = dataclasses.replace(cfg.model, anchor="motion", tactile=dataclasses.replace(
        cfg.model.tactile, motion_inputs=True))
    cfg.train = dataclasses.replace(cfg.train, ema_decay=0.99, eval_every=0,
                                    **({"loss": args.loss} if args.loss else {}))
    t0 = time.perf_counter()
    trainer = build_trainer(ns, cfg)
    trainer.pre_encode(progress=False)
    prep = time.perf_counter() - t0
    state = trainer.train(progress=False, max_seconds=args.train_minutes * 60)
    trainer.save(ckpt, training_state=False)
    shutil.rmtree(ckpt / TRAINING_DIR, ignore_errors=True)
    losses = state.losses
    return {"steps": state.step, "train_seconds": round(state.seconds, 1), "encode_seconds": round(prep, 1),
            "clips": len(trainer.clip_ids), "first_loss": float(np.mean(losses[:25])),
            "last_loss": float(np.mean(losses[-25:]))}


def evaluate(predictor, store, max_clips: int) -> list[dict]:
    from default_vs_trivial import score

    from dtwm_data import keys
    from dtwm_data.clip_window import window_from_clip

    k, rows = keys.OBSERVED_K, []
    for clip_id in store.clip_ids[:max_clips]:
        s = store.load(clip_id)
        gt = np.asarray(s.video[k + 1:])
        window = window_from_clip(s, k)
        cen, ok, last, last_ok = s.centroids[k + 1:], s.centroid_valid[k + 1:], s.centroids[k], s.centroid_valid[k]
        for wm in WORLD_MODELS:
            t0 = time.perf_counter()
            pred = predictor.configure(world_model=wm).predict(window, k, out_hw=gt.shape[1:3]).frames
            seconds = time.perf_counter() - t0
            rows.append({"clip_id": clip_id, "world_model": wm, "seconds": round(seconds, 3),
                         **score(pred, gt, cen, ok, last, last_ok)})
        print(clip_id, {r["world_model"]: round(r["hand_iou"], 3) for r in rows[-3:]}, flush=True)
    return rows


def compare(rows: list[dict]) -> dict:
    from dtwm_eval.stats import paired_difference

    by = {wm: {r["clip_id"]: r for r in rows if r["world_model"] == wm} for wm in WORLD_MODELS}
    out = {"means": {wm: {m: float(np.nanmean([r[m] for r in by[wm].values()])) for m in METRICS}
                     for wm in WORLD_MODELS}}
    for a, b in PAIRS:
        out[f"{a}-{b}"] = {}
        for m in METRICS:
            ci = paired_difference({c: float(r[m]) for c, r in by[a].items()},
                                   {c: float(r[m]) for c, r in by[b].items()})
            out[f"{a}-{b}"][m] = {"mean": ci.mean, "low": ci.low, "high": ci.high, "n": ci.n}
    return out


def render(table: dict, meta: dict) -> str:
    lines = [f"# Anchored pilot: {meta['train']['steps']} steps, {meta['eval_clips']} held-out clips", "",
             "| world model | " + " | ".join(METRICS) + " |", "|---" * (len(METRICS) + 1) + "|"]
    for wm, means in table["means"].items():
        lines.append(f"| {wm} | " + " | ".join(f"{means[m]:.4g}" for m in METRICS) + " |")
    lines += ["", "Clip-paired differences, mean [95% bootstrap interval] (lower is better for "
              + ", ".join(sorted(LOWER)) + "; area ratio: ideal 1):", "",
              "| pair | " + " | ".join(METRICS) + " |", "|---" * (len(METRICS) + 1) + "|"]
    for a, b in PAIRS:
        d = table[f"{a}-{b}"]
        lines.append(f"| {a} - {b} | " + " | ".join(
            f"{d[m]['mean']:+.3g} [{d[m]['low']:+.3g}, {d[m]['high']:+.3g}]" for m in METRICS) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    from default_vs_trivial import held_out_clips

    from dtwm_model.inference.predictor import Predictor
    from dtwm_model.training.train_default import prepare_clips

    args = parse_args(argv)
    import default_vs_trivial  # noqa: F401 - every module loaded now: the run uses one version of the code

    import dtwm_eval.hand_metrics  # noqa: F401
    import dtwm_eval.stats  # noqa: F401
    import dtwm_model.inference.anchoring  # noqa: F401
    import dtwm_model.training.build  # noqa: F401
    import dtwm_model.training.trainer  # noqa: F401

    args.work.mkdir(parents=True, exist_ok=True)
    args.out.mkdir(parents=True, exist_ok=True)
    import torch

    # one thread: on a CPU shared with other work two OpenMP threads wait on each other (a first
    # training step took 87 s with two threads while the machine's load was 12)
    torch.set_num_threads(args.threads)
    t0 = time.perf_counter()
    clips = args.work / "train" / "clips"
    if not (args.reuse and (clips / "channel_stats.json").is_file()):
        clips = prepare_clips(args.work / "train", args.episodes, args.seed, progress=False)
    prepare = time.perf_counter() - t0
    ckpt = args.work / "ckpt"
    meta = {"command": " ".join(sys.argv), "train_episodes": args.episodes, "prepare_seconds": round(prepare, 1),
            "loss": args.loss or "preset",
            "train": train(args, clips, ckpt)}
    print("trained:", meta["train"], flush=True)
    store = held_out_clips(args.work / "heldout", args.eval_episodes, 1)
    predictor = Predictor.from_checkpoint(ckpt)
    t1 = time.perf_counter()
    rows = evaluate(predictor, store, args.max_clips)
    meta.update(eval_clips=len({r["clip_id"] for r in rows}), eval_seconds=round(time.perf_counter() - t1, 1),
                total_seconds=round(time.perf_counter() - t0, 1))
    table = compare(rows)
    with open(args.out / "per_clip.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["clip_id", "world_model", "seconds", *METRICS])
        w.writeheader()
        for r in rows:
            w.writerow({k: (round(v, 5) if isinstance(v, float) else v) for k, v in r.items() if k in w.fieldnames})
    (args.out / "summary.json").write_text(json.dumps({"meta": meta, **table}, indent=1) + "\n")
    (args.out / "summary.md").write_text(render(table, meta))
    print(render(table, meta))
    return 0


if __name__ == "__main__":
    sys.exit(main())

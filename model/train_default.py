"""Train the bundled default model (``dtwm_model/default/``): tiny DTWM on a synthetic corpus, CPU.

    python -m dtwm_model.train_default --out model/default            # <= 28 minutes on 2 cores
    python -m dtwm_model.train_default --out /tmp/smoke --steps 50 --episodes 4   # smoke run

Pipeline: ``synthesize_corpus`` (seeded) -> clip cache -> ``dtwm stats`` over the clips (channel
statistics, release predictors) -> the motion layer (``dtwm_model.motion``: the hand head on
``--motion-episodes`` video-free synthetic episodes, and its vision-only twin, the camera
forecast on the clips' videos), first, because the tiny preset's transformer is anchored on its
composite (``ModelConfig.anchor = 'motion'``: each training sample's reference encodes it) ->
PCA codec fitted on the clips' video and skeleton renders -> ``Trainer`` on the tiny preset
(anchored x0 prediction, shift 3, EMA 0.999, K in {8, 12, 16}) -> the checkpoint written to
``--out`` without optimizer state (a few MB of safetensors), with
``training_log.jsonl``, the release predictors the ROS node's diagnostics load, and
``provenance.json`` (command, corpus, steps, seconds, the last held-out check, versions).

A second small corpus (seed 1000 + ``--seed``) is the held-out check: every ``eval_every`` steps
the training log gets the mean-prediction and sampled scores against "hold frame K" on its
clips, and at the end the better mode's step count is stored in the checkpoint's sampler config
(what the node and ``dtwm predict`` use by default). ``--max-minutes`` caps the whole run: on a
CPU shared with other work training stops early (logged) rather than overrun. The corpora and
clip caches live under ``--work`` (a temporary folder by default).

The held-out comparison with the trivial forecast is ``benchmarks/default_vs_trivial.py`` (it
synthesises its own corpus with seed 1, so every evaluated episode is unseen by both the
training and the check that chose the sampler mode).
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_EPISODES = 40
DEFAULT_STEPS = 3000
DEFAULT_BATCH = 4
HELDOUT_SEED_OFFSET = 1000
DEFAULT_MINUTES = 28.0
DEFAULT_MOTION_EPISODES = 600
FINISH_RESERVE_S = 120.0


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m dtwm_model.train_default", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, required=True, help="checkpoint folder (the package's: model/default)")
    p.add_argument("--steps", type=int, default=DEFAULT_STEPS, help=f"optimizer steps (default {DEFAULT_STEPS})")
    p.add_argument("--episodes", type=int, default=DEFAULT_EPISODES,
                   help=f"synthetic episodes (default {DEFAULT_EPISODES}, ~5 clips each)")
    p.add_argument("--batch-size", type=int, default=DEFAULT_BATCH, help=f"clips per step (default {DEFAULT_BATCH})")
    p.add_argument("--seed", type=int, default=0, help="corpus and training seed")
    p.add_argument("--heldout-episodes", type=int, default=3,
                   help=f"episodes of the held-out check corpus (seed {HELDOUT_SEED_OFFSET} + --seed)")
    p.add_argument("--heldout-clips", type=int, default=8,
                   help="held-out clips scored every eval_every steps (0: no check, the sampler "
                        "mode stays the preset's)")
    p.add_argument("--max-minutes", type=float, default=DEFAULT_MINUTES,
                   help=f"wall-clock budget of the whole run, preparation included (default "
                        f"{DEFAULT_MINUTES:g}); training stops early, with its check and save, when "
                        f"it would overrun (shared CPUs); 0 = no limit")
    p.add_argument("--motion-episodes", type=int, default=DEFAULT_MOTION_EPISODES,
                   help=f"video-free synthetic episodes the hand head of the motion layer learns from "
                        f"(default {DEFAULT_MOTION_EPISODES}; 0: no motion layer)")
    p.add_argument("--work", type=Path, default=None, help="folder for the corpus and clip cache (default: temporary)")
    p.add_argument("--keep-work", action="store_true", help="keep --work when it is temporary")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p.parse_args(argv)


def heldout_clips(work: Path, episodes: int, seed: int) -> Path:
    """Clips of a corpus with another seed for the held-out check during training (a seed the
    benchmark does not use either: it synthesises its own, seed 1)."""
    from dtwm_data.clips import build_clip_cache
    from dtwm_data.synth import synthesize_corpus

    synthesize_corpus(work / "heldout_corpus", episodes=episodes, seed=seed, overwrite=True)
    build_clip_cache(work / "heldout_corpus", work / "heldout_clips", progress=False, overwrite=True)
    return work / "heldout_clips"


def prepare_clips(work: Path, episodes: int, seed: int, progress: bool) -> Path:
    """Synthetic corpus -> clip cache -> the corpus statistics of every clip, written into the clip
    folder (``channel_stats.json``, the contact table, ``release_predictor_chunk{1,2}.json``)."""
    from dtwm_data.clips import build_clip_cache
    from dtwm_data.corpus_stats import stats_from_clips
    from dtwm_data.synth import synthesize_corpus

    corpus, clips = work / "corpus", work / "clips"
    synthesize_corpus(corpus, episodes=episodes, seed=seed, progress=progress, overwrite=True)
    report = build_clip_cache(corpus, clips, progress=progress, overwrite=True)
    if report.skipped:
        print(f"note: {len(report.skipped)} synthetic episode(s) skipped: {report.skipped}", file=sys.stderr)
    stats_from_clips(clips, clips, split="all", n_boot=200, seed=seed, progress=progress)
    return clips


def copy_release_predictors(clips: Path, out: Path) -> list[str]:
    """The release predictors of the training corpus go with the model (the ROS node's
    diagnostics load them from the checkpoint folder)."""
    from dtwm_data import keys

    copied = []
    for name in keys.RELEASE_PREDICTOR_FILES.values():
        if (clips / name).is_file():
            shutil.copy2(clips / name, out / name)
            copied.append(name)
    return copied


def _versions() -> dict:
    import diffusers
    import torch
    import transformers

    return {"python": platform.python_version(), "torch": torch.__version__,
            "diffusers": diffusers.__version__, "transformers": transformers.__version__}


def add_motion_layer(args: argparse.Namespace, work: Path, clips: Path) -> dict:
    """The motion layer into ``--out`` (its figures, for the provenance); ~2-3 minutes."""
    from .motion_training import MOTION_SEED_OFFSET, synthetic_motion_corpus, train_motion

    corpus = synthetic_motion_corpus(work / "motion_corpus", args.motion_episodes, args.seed)
    label = f"synthetic, {args.motion_episodes} video-free episodes, seed {MOTION_SEED_OFFSET + args.seed}"
    return train_motion(args.out, corpus, clips, seed=args.seed, corpus_label=label,
                        log=None if args.no_progress else print)


def train_default(args: argparse.Namespace) -> Path:
    from .checkpoint import TRAINING_DIR
    from .build import build_trainer

    temporary = args.work is None
    work = Path(tempfile.mkdtemp(prefix="dtwm_default_")) if temporary else args.work
    work.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    try:
        clips = prepare_clips(work, args.episodes, args.seed, not args.no_progress)
        heldout = heldout_clips(work, args.heldout_episodes, HELDOUT_SEED_OFFSET + args.seed) \
            if args.heldout_clips > 0 else None
        args.out.mkdir(parents=True, exist_ok=True)
        # the motion layer first: a motion-anchored transformer trains on top of its composite
        motion = add_motion_layer(args, work, clips) if args.motion_episodes > 0 else None
        prep = time.perf_counter() - start
        ns = argparse.Namespace(
            config="tiny", clips=clips, out=args.out, split="all", steps=args.steps,
            batch_size=args.batch_size, lr=None, seed=args.seed, log_every=None,
            save_every=max(args.steps, 1), resume=None, init=None, stats=None, transformer=None,
            vae=None, text_encoder=None, latent_cache=None, max_clips=None, no_progress=args.no_progress,
            heldout=heldout, heldout_clips=args.heldout_clips)
        if (args.out / "training_log.jsonl").exists():
            (args.out / "training_log.jsonl").unlink()  # a fresh run, not a continuation
        trainer = build_trainer(ns)
        trainer.pre_encode(progress=not args.no_progress)
        # the final check and save run after the budget is reached: keep FINISH_RESERVE_S for them
        budget = None if args.max_minutes is None else \
            max(60.0, args.max_minutes * 60 - (time.perf_counter() - start) - FINISH_RESERVE_S)
        state = trainer.train(progress=not args.no_progress, max_seconds=budget)
        shutil.rmtree(args.out / TRAINING_DIR, ignore_errors=True)  # keep the packaged default small
        release = copy_release_predictors(clips, args.out)
        provenance = {
            "command": "python -m dtwm_model.train_default " + " ".join(sys.argv[1:]),
            "corpus": {"synthetic_episodes": args.episodes, "seed": args.seed, "clips": len(trainer.clip_ids)},
            "steps": state.step, "batch_size": args.batch_size, "train_seconds": round(state.seconds, 1),
            "prepare_seconds": round(prep, 1), "total_seconds": round(time.perf_counter() - start, 1),
            "final_loss": float(sum(state.losses[-50:]) / max(len(state.losses[-50:]), 1)),
            "heldout_check": trainer.last_check,
            "sampler_steps": trainer.cfg.sampler.num_inference_steps,
            "release_predictors": release,
            "motion_layer": motion,
            "versions": _versions(),
        }
        (args.out / "provenance.json").write_text(json.dumps(provenance, indent=2) + "\n")
        return args.out
    finally:
        if temporary and not args.keep_work:
            shutil.rmtree(work, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if not args.max_minutes:
        args.max_minutes = None
    out = train_default(args)
    info = json.loads((out / "provenance.json").read_text())
    print(f"default model -> {out} ({info['steps']} steps, {info['total_seconds']:.0f} s, "
          f"final loss {info['final_loss']:.4f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

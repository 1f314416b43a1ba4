"""Train the bundled default model (``dtwm_model/default/``): tiny DTWM on a synthetic corpus, CPU.

    python -m dtwm_model.training.train_default --out model/default            # <= 50 minutes on 2 cores
    python -m dtwm_model.training.train_default --out runs/smoke --steps 50 --episodes 4   # smoke run

A long run in sessions (the normal way to train the default past the 50-minute budget): give a
persistent ``--work`` and a budget per session, then ``--resume`` with the same options::

    python -m dtwm_model.training.train_default --out runs/long --work runs/long_work --steps 20000 \
        --windows sliding --max-minutes 60
    python -m dtwm_model.training.train_default --out runs/long --work runs/long_work --steps 20000 \
        --windows sliding --max-minutes 60 --resume        # continues step count and log

A session that stops on its budget leaves ``--out`` resumable (its ``training_state/``) and a
checkpoint every ``--checkpoint-minutes`` (default 10) under ``--out/checkpoints/last``, so a
killed job loses at most that much; ``--resume`` continues from the later of the two, reusing
the corpus and clip cache under ``--work`` (synthesised once, seeded). Each session still ends
with a complete, loadable default (motion layer included); a run that reaches ``--steps`` drops
the optimizer state as before.

Pipeline: ``synthesize_corpus`` (seeded) -> clip cache -> ``dtwm stats`` over the clips (channel
statistics, release predictors) -> PCA codec fitted on the clips' video and skeleton renders ->
``Trainer`` on the tiny preset (anchored x0 prediction, shift 3, EMA 0.999, K in {8, 12, 16})
-> the motion layer (``dtwm_model.inference.motion``: the hand head on ``--motion-episodes`` video-free
synthetic episodes, its vision-only twin, the camera forecast on the clips' videos; fitted first
instead when the preset's ``ModelConfig.anchor`` is 'motion', whose transformer trains on top of
its composite) -> the checkpoint written to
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
import dataclasses
import json
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_EPISODES = 120
DEFAULT_STEPS = 8000
DEFAULT_BATCH = 4
HELDOUT_SEED_OFFSET = 1000
DEFAULT_MINUTES = 50.0
DEFAULT_MOTION_EPISODES = 600
FINISH_RESERVE_S = 120.0
MOTION_RESERVE_S = 480.0  # the motion layer after training: corpus, hand head, its vision-only twin, camera fit


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m dtwm_model.training.train_default",
                                description=__doc__.split("\n\n")[0])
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
    p.add_argument("--windows", choices=("clips", "sliding"), default="sliding",
                   help="transformer samples: the clips (starts 0, 49, ...) or sliding windows at any "
                        "start frame (dtwm_model.training.latent_windows)")
    p.add_argument("--window-stride", type=int, default=1, help="start stride of --windows sliding (1, 2, 4)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --out (needs --work of the first session): its later of "
                        "--out and --out/checkpoints/last")
    p.add_argument("--checkpoint-minutes", type=float, default=10.0,
                   help="minutes between resumable checkpoints (<out>/checkpoints/last; 0 = none)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = p.parse_args(argv)
    if args.resume and args.work is None:
        p.error("--resume needs --work (the corpus and clip cache of the first session)")
    return args


def resume_point(out: Path) -> Path | None:
    """The checkpoint a ``--resume`` continues: of ``out`` and ``out/checkpoints/last``, the one
    with training state and the higher step (None when neither has any)."""
    from dtwm_model.checkpoint import TRAINING_DIR, load_training_state

    from .trainer import LAST_CHECKPOINT

    best, best_step = None, -1
    for cand in (out, out / LAST_CHECKPOINT):
        if (cand / TRAINING_DIR).is_dir():
            try:
                step = int(load_training_state(cand)["step"])
            except (FileNotFoundError, ValueError, KeyError):
                continue
            if step > best_step:
                best, best_step = cand, step
    return best


def heldout_clips(work: Path, episodes: int, seed: int) -> Path:
    """Clips of a corpus with another seed for the held-out check during training (a seed the
    benchmark does not use either: it synthesises its own, seed 1)."""
    from dtwm_data import keys
    from dtwm_data.clips import build_clip_cache
    from dtwm_data.synth import synthesize_corpus

    if (work / "heldout_clips" / keys.CLIP_MANIFEST).is_file():
        return work / "heldout_clips"  # a resumed run: the same seeded corpus
    synthesize_corpus(work / "heldout_corpus", episodes=episodes, seed=seed, overwrite=True)
    build_clip_cache(work / "heldout_corpus", work / "heldout_clips", progress=False, overwrite=True)
    return work / "heldout_clips"


def prepare_clips(work: Path, episodes: int, seed: int, progress: bool) -> Path:
    """Synthetic corpus -> clip cache -> the corpus statistics of every clip, written into the clip
    folder (``channel_stats.json``, the contact table, ``release_predictor_chunk{1,2}.json``)."""
    from dtwm_data import keys
    from dtwm_data.clips import build_clip_cache
    from dtwm_data.corpus_stats import stats_from_clips
    from dtwm_data.synth import synthesize_corpus

    corpus, clips = work / "corpus", work / "clips"
    if (clips / keys.CLIP_MANIFEST).is_file() and (clips / keys.CHANNEL_STATS_FILE).is_file():
        return clips  # a resumed run: the same seeded corpus, already cut and measured
    synthesize_corpus(corpus, episodes=episodes, seed=seed, progress=progress, overwrite=True)
    report = build_clip_cache(corpus, clips, progress=progress, overwrite=True)
    if report.skipped:
        print(f"note: {len(report.skipped)} synthetic episode(s) skipped: {report.skipped}", file=sys.stderr)
    stats_from_clips(clips, clips, split="all", n_boot=200, seed=seed, progress=progress)
    return clips


def copy_release_predictors(clips: Path, out: Path) -> list[str]:
    """The release predictors of the training corpus go with the model (the ROS node's
    diagnostics load them from the checkpoint folder)."""
    from dtwm_model.checkpoint import RELEASE_PREDICTOR_FILES

    copied = []
    for name in RELEASE_PREDICTOR_FILES.values():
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
    """The motion layer and its vision-only twin into ``--out`` (its figures, for the provenance);
    ~5-7 minutes at 600 episodes."""
    from .motion_training import MOTION_SEED_OFFSET, synthetic_motion_corpus, train_motion

    corpus = synthetic_motion_corpus(work / "motion_corpus", args.motion_episodes, args.seed)
    label = f"synthetic, {args.motion_episodes} video-free episodes, seed {MOTION_SEED_OFFSET + args.seed}"
    return train_motion(args.out, corpus, clips, seed=args.seed, corpus_label=label,
                        log=None if args.no_progress else print)


def _preset_anchor() -> str:
    """``ModelConfig.anchor`` of the tiny preset this recipe trains."""
    from dtwm_model.network.pipeline_config import DTWMConfig

    return DTWMConfig.tiny().model.anchor


def train_default(args: argparse.Namespace) -> Path:
    from dtwm_model.checkpoint import TRAINING_DIR

    from .build import TrainOptions, build_trainer

    temporary = args.work is None
    work = Path(tempfile.mkdtemp(prefix="dtwm_default_")) if temporary else args.work
    work.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    try:
        clips = prepare_clips(work, args.episodes, args.seed, not args.no_progress)
        heldout = heldout_clips(work, args.heldout_episodes, HELDOUT_SEED_OFFSET + args.seed) \
            if args.heldout_clips > 0 else None
        args.out.mkdir(parents=True, exist_ok=True)
        # a motion-anchored transformer (ModelConfig.anchor 'motion') trains on top of the motion
        # layer's composite, so that layer comes first; the tiny preset ('held') fits it last
        motion_first = args.motion_episodes > 0 and _preset_anchor() == "motion"
        motion_last = args.motion_episodes > 0 and not motion_first
        motion = add_motion_layer(args, work, clips) if motion_first else None
        prep = time.perf_counter() - start
        options = TrainOptions(
            config="tiny", clips=clips, out=args.out, split="all", steps=args.steps,
            batch_size=args.batch_size, seed=args.seed, save_every=max(args.steps, 1),
            no_progress=args.no_progress, heldout=heldout, heldout_clips=max(args.heldout_clips, 1),
            windows=args.windows, window_stride=args.window_stride,
            motion=args.out if motion_first else None)
        if args.resume:
            resume = resume_point(args.out)
            if resume is None:
                raise SystemExit(f"--resume: no resumable checkpoint in {args.out} (nor its "
                                 f"checkpoints/last); start without --resume")
            # the checkpoint's config, with --steps / --batch-size applied
            options = dataclasses.replace(options, resume=resume, config=None)
        elif (args.out / "training_log.jsonl").exists():
            (args.out / "training_log.jsonl").unlink()  # a fresh run, not a continuation
        trainer = build_trainer(options)
        trainer.pre_encode(progress=not args.no_progress)
        # the final check and save run after the budget is reached: keep FINISH_RESERVE_S for them
        budget = None if args.max_minutes is None else \
            max(60.0, args.max_minutes * 60 - (time.perf_counter() - start) - FINISH_RESERVE_S
                - (MOTION_RESERVE_S if motion_last else 0.0))
        state = trainer.train(progress=not args.no_progress, max_seconds=budget,
                              checkpoint_every_s=(args.checkpoint_minutes or 0) * 60 or None)
        if state.step >= trainer.tc.max_steps:  # finished: keep the packaged default small
            shutil.rmtree(args.out / TRAINING_DIR, ignore_errors=True)
            shutil.rmtree(args.out / "checkpoints", ignore_errors=True)
        release = copy_release_predictors(clips, args.out)
        if motion_last:
            motion = add_motion_layer(args, work, clips)
        provenance = {
            "command": "python -m dtwm_model.training.train_default " + " ".join(sys.argv[1:]),
            "corpus": {"synthetic_episodes": args.episodes, "seed": args.seed, "clips": len(trainer.clip_ids)},
            "steps": state.step, "target_steps": trainer.tc.max_steps, "windows": args.windows,
            "resumed_from": str(options.resume) if options.resume else None, "batch_size": args.batch_size,
            "train_seconds": round(state.seconds, 1),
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

"""``dtwm train``: train DTWM on a clip cache (accelerate).

    dtwm train --config tiny --clips clips/ --out runs/tiny [--steps 3000]
    dtwm train --config full --clips clips/ --out runs/full --transformer Wan2.2-Fun-5B-InP/ \\
        --vae Wan2.2_VAE.pth --text-encoder umt5-xxl/
    # the paper's 2-GPU run (DeepSpeed ZeRO-2, optimizer states offloaded to the CPU):
    accelerate launch --config_file config/accelerate_zero2.yaml -m dtwm_model.commands.train \\
        --config full --clips clips/ --out runs/full --transformer ... --vae ... --text-encoder ...
    dtwm train --resume runs/tiny --clips clips/ --out runs/tiny --steps 6000
    # data-parallel on 2 processes (DDP; gloo on a machine without CUDA, NCCL with GPUs):
    accelerate launch --multi_gpu --num_processes 2 -m dtwm_model.commands.train \
        --config tiny --clips clips/ --out runs/tiny2

``accelerate launch --cpu`` starts one process whatever ``--num_processes`` says (accelerate
1.15: its multi-CPU launcher is mpirun with a hostfile); ``--multi_gpu`` is its torchrun
launcher, and without CUDA the processes join over gloo. ``--batch-size`` is per process.

Writes ``<out>/`` as a checkpoint (``dtwm_model.checkpoint``) at the end, intermediate ones
under ``<out>/checkpoints/step-NNNNNN/``, and ``<out>/training_log.jsonl`` (step, loss, lr,
grad_norm, seconds). The channel statistics come from ``--stats`` or ``<clips>/channel_stats.json``,
else they are computed from the training clips. The PCA codec (tiny) is fitted on the training
clips unless the resumed/initial checkpoint carries one.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from dtwm_data import keys


def configure_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=None,
                        help="tiny | full | path to a DTWMConfig JSON (default: the --resume "
                             "checkpoint's config, else tiny)")
    parser.add_argument("--variant", default=None,
                        help="tactile pathway variant: a name registered in dtwm_model.variants "
                             "(docs/VARIANTS.md; `dtwm model-info` counts each); default: the "
                             "config's")
    parser.add_argument("--clips", required=True, type=Path, help="clip cache written by `dtwm clips`")
    parser.add_argument("--out", required=True, type=Path, help="run folder (final checkpoint + log)")
    parser.add_argument("--split", default=keys.SPLIT_TRAIN,
                        help="clip list under <clips>/splits/ (default train; 'all' = every clip)")
    parser.add_argument("--steps", type=int, default=None, help="total optimizer steps (TrainConfig.max_steps)")
    parser.add_argument("--batch-size", type=int, default=None, help="clips per process per step")
    parser.add_argument("--lr", type=float, default=None, help="learning rate")
    parser.add_argument("--seed", type=int, default=None, help="seed of data, K, timestep and noise draws")
    parser.add_argument("--log-every", type=int, default=None, help="steps between log lines")
    parser.add_argument("--save-every", type=int, default=None, help="steps between checkpoints")
    parser.add_argument("--resume", type=Path, default=None,
                        help="checkpoint to continue (parameters, optimizer, step)")
    parser.add_argument("--init", type=Path, default=None,
                        help="checkpoint whose trained parameters start a new run (step 0)")
    parser.add_argument("--stats", type=Path, default=None, help="channel_stats.json")
    parser.add_argument("--transformer", type=Path, default=None,
                        help="original-format Wan2.2-Fun-5B-InP folder (full config)")
    parser.add_argument("--vae", type=Path, default=None, help="Wan2.2_VAE.pth (full config)")
    parser.add_argument("--text-encoder", type=Path, default=None, help="umt5-xxl folder (full config)")
    parser.add_argument("--latent-cache", type=Path, default=None,
                        help="persist per-clip encodings here (default: memory only)")
    parser.add_argument("--max-clips", type=int, default=None, help="use at most this many training clips")
    parser.add_argument("--heldout", type=Path, default=None,
                        help="clip cache of unseen episodes for the held-out check against the held "
                             "frame (every TrainConfig.eval_every steps; picks the sampler mode)")
    parser.add_argument("--heldout-clips", type=int, default=8, help="clips of --heldout to score")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


# ---------------------------------------------------------------------------- pieces
def resolve_config(args):
    """DTWMConfig from --config / --resume, with the command-line overrides applied."""
    from ..checkpoint import read_config
    from ..pipeline_config import DTWMConfig

    if args.config is not None:
        cfg = DTWMConfig.preset(args.config)
    elif args.resume is not None:
        cfg = read_config(args.resume)
    else:
        cfg = DTWMConfig.tiny()
    train = {k: v for k, v in {"max_steps": args.steps, "batch_size": args.batch_size,
                               "learning_rate": args.lr, "seed": args.seed,
                               "log_every": args.log_every, "save_every": args.save_every}.items()
             if v is not None}
    if train:
        cfg.train = dataclasses.replace(cfg.train, **train)
    variant = getattr(args, "variant", None)
    if variant is not None:
        cfg.model.tactile = dataclasses.replace(cfg.model.tactile, variant=variant)
    if args.vae is not None:
        cfg.codec = dataclasses.replace(cfg.codec, vae_path=str(args.vae))
    if args.text_encoder is not None:
        cfg.text = dataclasses.replace(cfg.text, encoder_path=str(args.text_encoder))
    return cfg


def training_clip_ids(store, split: str, max_clips: int | None = None) -> list[str]:
    """The split's clip ids (all clips when the split file is missing, with a note)."""
    if split == "all":
        ids = list(store.clip_ids)
    elif (Path(store.root) / keys.SPLITS_DIR / f"{split}.txt").is_file():
        ids = store.split(split)
    else:
        print(f"note: {store.root}/{keys.SPLITS_DIR}/{split}.txt not found; training on all "
              f"{len(store)} clips (write splits with `dtwm splits`)", file=sys.stderr)
        ids = list(store.clip_ids)
    return ids[:max_clips] if max_clips else ids


def load_or_compute_stats(store, ids: list[str], path: Path | None, checkpoint: Path | None):
    """Channel statistics: a checkpoint's, --stats, <clips>/channel_stats.json, else computed."""
    from dtwm_data.channels import ChannelStats, compute_channel_stats

    from ..checkpoint import STATS_FILE

    for candidate in (checkpoint and checkpoint / STATS_FILE, path, Path(store.root) / keys.CHANNEL_STATS_FILE):
        if candidate is not None and Path(candidate).is_file():
            return ChannelStats.load(candidate)
    if path is not None:
        raise FileNotFoundError(f"--stats {path}: file not found")
    print(f"note: no {keys.CHANNEL_STATS_FILE}; computing channel statistics over {len(ids)} "
          f"training clips", file=sys.stderr)
    return compute_channel_stats(store.arrays(c)[keys.CLIP_KEY_PRESSURE].astype("float32") for c in ids)


def fit_codec(cfg, store, ids: list[str], checkpoint: Path | None, progress: bool = True):
    """The codec: a checkpoint's PCA state, else fitted on up to ``fit_max_clips`` clips (plus
    their skeleton renders, which the codec also encodes); the Wan VAE loads its file."""
    import numpy as np
    from tqdm.auto import tqdm

    from dtwm_data.skeleton import Pinhole, render_skeletons

    from ..checkpoint import read_codec_state
    from ..codec import build_codec
    from ..inputs import frames_to_tensor

    state = read_codec_state(checkpoint) if checkpoint is not None else None
    codec = build_codec(cfg.codec, state=state)
    if cfg.codec.kind != "pca" or state is not None:
        return codec
    pick = np.random.default_rng([cfg.train.seed, 11]).permutation(len(ids))[: cfg.codec.fit_max_clips]
    hw, cam = (cfg.height, cfg.width), Pinhole.wilor_default()

    def videos():
        for i in tqdm(sorted(pick), desc="fit PCA codec", disable=not progress):
            s = store.load(ids[i])
            yield frames_to_tensor(s.video, hw)
            yield frames_to_tensor(render_skeletons(s.joints, s.joints_valid, cam, hw), hw)

    return codec.fit(videos())


def heldout_check(path: Path | None, max_clips: int):
    """A HeldOutCheck on the first ``max_clips`` clips of the clip cache ``path`` (or None)."""
    if path is None:
        return None
    from dtwm_data.clips import ClipStore

    from ..heldout import HeldOutCheck

    store = ClipStore(path)
    return HeldOutCheck([store.load(c) for c in store.clip_ids[:max_clips]])


def build_trainer(args, cfg=None):
    """Everything ``run`` needs, as a ready ``Trainer`` (also used by ``train_default``)."""
    import torch
    from dtwm_data.clips import ClipStore

    from ..checkpoint import read_text_state, read_trained_parameters
    from ..inputs import InputBuilder
    from ..loading import apply_lora, build_model, load_trainable_state_dict
    from ..text import PromptEncoder, build_tiny_umt5
    from ..training import Trainer

    cfg = cfg or resolve_config(args)
    store = ClipStore(args.clips)
    ids = training_clip_ids(store, args.split, args.max_clips)
    if not ids:
        raise ValueError(f"{args.clips}: no training clips")
    source = args.resume or args.init
    stats = load_or_compute_stats(store, ids, args.stats, source)
    codec = fit_codec(cfg, store, ids, source, progress=not args.no_progress)
    cuda = torch.cuda.is_available()
    # Random initial weights (the tiny text encoder, a backbone built without pretrained
    # weights, new modules) follow the run's seed, so runs are reproducible and pairable.
    torch.manual_seed(cfg.train.seed)
    encoder = None
    if cfg.text.kind == "tiny":
        encoder = build_tiny_umt5(cfg.text)
        text_state = read_text_state(source) if source is not None else None
        if text_state is not None:
            encoder.load_state_dict(text_state)
    text = PromptEncoder(cfg.text, encoder=encoder, device="cuda" if cuda else "cpu")
    # float32 weights everywhere; on GPU accelerate's bf16 autocast runs the matmuls in bf16
    # (the paper's "bf16 precision"), with float32 master copies of the trained parameters
    model = build_model(cfg.model, pretrained=args.transformer, dtype=torch.float32)
    apply_lora(model, cfg.model.lora)
    if args.init is not None and args.resume is None:
        load_trainable_state_dict(model, read_trained_parameters(args.init), source=str(args.init))
    builder = InputBuilder(codec.to("cuda" if cuda else "cpu"), stats, (cfg.height, cfg.width),
                           pathway=model.tactile, anchored=cfg.model.prediction == "x0_anchored")
    heldout = heldout_check(getattr(args, "heldout", None), getattr(args, "heldout_clips", 8))
    trainer = Trainer(cfg, model, builder, text, store, ids, args.out, cache_dir=args.latent_cache, stats=stats,
                      heldout=heldout)
    if args.resume is not None:
        trainer.resume(args.resume)
    return trainer


def run(args: argparse.Namespace) -> int:
    try:
        trainer = build_trainer(args)
    except (FileNotFoundError, ValueError) as exc:
        raise SystemExit(f"dtwm train: {exc}") from None
    progress = not args.no_progress
    n = len(trainer.clip_ids)
    print(f"training {trainer.cfg.name} on {n} clips -> {args.out} "
          f"(steps {trainer.state.step}..{trainer.tc.max_steps}, device {trainer.accelerator.device})")
    trainer.pre_encode(progress=progress)
    state = trainer.train(progress=progress)
    print(f"done: step {state.step}, {state.seconds:.1f} s of training; checkpoint {args.out}, "
          f"log {trainer.log.path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="dtwm train", description=__doc__.split("\n\n")[0])
    configure_parser(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":  # accelerate launch -m dtwm_model.commands.train ...
    sys.exit(main())

"""Assembling a training run: the config, clips, statistics, codec and held-out check of a
``Trainer`` from ``dtwm train``'s options.

``args`` is the ``argparse.Namespace`` of ``dtwm train`` (``dtwm_model.commands.train``) or
any object with the same attributes (``train_default`` builds one): ``config``, ``variant``,
``clips``, ``out``, ``split``, ``steps``, ``batch_size``, ``lr``, ``seed``, ``log_every``,
``save_every``, ``resume``, ``init``, ``stats``, ``transformer``, ``vae``, ``text_encoder``,
``latent_cache``, ``max_clips``, ``heldout``, ``heldout_clips``, ``no_progress``.

Imports nothing heavy at module level (torch and the model come in with the functions that
need them), so the command module can import it for ``dtwm --help``.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from dtwm_data import keys

__all__ = ["build_trainer", "motion_anchor_layer", "fit_codec", "heldout_check", "load_or_compute_stats", "resolve_config",
           "training_clip_ids"]


def resolve_config(args):
    """DTWMConfig from --config / --resume, with the command-line overrides applied."""
    from .checkpoint import read_config
    from .pipeline_config import DTWMConfig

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

    from .checkpoint import STATS_FILE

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

    from .checkpoint import read_codec_state
    from .codec import build_codec
    from .inputs import frames_to_tensor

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

    from .heldout import HeldOutCheck

    store = ClipStore(path)
    return HeldOutCheck([store.load(c) for c in store.clip_ids[:max_clips]])


def motion_anchor_layer(cfg, args):
    """The motion layer a ``ModelConfig.anchor = 'motion'`` model trains on top of (None for
    'held'): from ``args.motion`` (a checkpoint folder), else --resume, --init or --out, the
    first that has one. It must be fitted first (``dtwm train-motion``): each training sample's
    reference is its composite."""
    if cfg.model.anchor != "motion":
        return None
    from .motion import MotionLayer, has_motion

    candidates = [getattr(args, name, None) for name in ("motion", "resume", "init", "out")]
    for folder in (Path(c) for c in candidates if c is not None):
        if has_motion(folder):
            _carry_motion_files(folder, Path(args.out))
            return MotionLayer.load(folder)
    raise FileNotFoundError(
        f"model.anchor 'motion' trains on the motion layer's composite, but none of {candidates} has "
        f"a motion layer (motion.safetensors): fit it first, `dtwm train-motion --checkpoint <out> ...`")


def _carry_motion_files(source: Path, out: Path) -> None:
    """The checkpoint written to ``out`` needs the layer it was trained on top of."""
    import shutil

    from .checkpoint import MOTION_CONFIG, MOTION_FILE
    from .motion import VISION_CONFIG, VISION_FILE

    if source.resolve() == out.resolve():
        return
    out.mkdir(parents=True, exist_ok=True)
    for name in (MOTION_CONFIG, MOTION_FILE, VISION_CONFIG, VISION_FILE):
        if (source / name).is_file():
            shutil.copy2(source / name, out / name)


def build_trainer(args, cfg=None):
    """A ready ``Trainer`` for the options ``args`` (``dtwm train``, ``train_default``)."""
    import torch
    from dtwm_data.clips import ClipStore

    from .checkpoint import read_text_state, read_trained_parameters
    from .inputs import InputBuilder
    from .loading import apply_lora, build_model, load_trainable_state_dict
    from .text import PromptEncoder, build_tiny_umt5
    from .training import Trainer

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
    anchored = cfg.model.prediction == "x0_anchored"
    motion = motion_anchor_layer(cfg, args) if anchored else None
    builder = InputBuilder(codec.to("cuda" if cuda else "cpu"), stats, (cfg.height, cfg.width),
                           pathway=model.tactile, anchored=anchored, motion_layer=motion,
                           anchor_ks=tuple(cfg.train.k_choices) if motion is not None else ())
    heldout = heldout_check(getattr(args, "heldout", None), getattr(args, "heldout_clips", 8))
    if heldout is not None:
        heldout.motion_layer = motion
    trainer = Trainer(cfg, model, builder, text, store, ids, args.out, cache_dir=args.latent_cache, stats=stats,
                      heldout=heldout)
    if args.resume is not None:
        trainer.resume(args.resume)
    return trainer

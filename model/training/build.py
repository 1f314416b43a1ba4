"""Assembling a training run: the config, clips, statistics, codec and held-out check of a
``Trainer`` from :class:`TrainOptions` (``dtwm train`` converts its command line with
:meth:`TrainOptions.from_namespace`; ``train_default`` builds them directly). The text encoder
and the network come from ``dtwm_model.assemble``, shared with the predictor.
Training samples are the cached clips or sliding windows at any start frame
(``windows``: ``dtwm_model.training.latent_windows``); ``levers`` picks the CPU loop settings
(``dtwm_model.training.train_levers``).

Imports nothing heavy at module level (torch and the model come in with the functions that
need them), so the command module can import it for ``dtwm --help``.
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass
from pathlib import Path

from dtwm_data import keys
from dtwm_data.config_base import check

__all__ = ["TrainOptions", "build_trainer", "fit_codec", "heldout_check", "load_or_compute_stats",
           "motion_anchor_layer", "resolve_config", "sliding_windows", "training_clip_ids"]


def _path(value) -> Path | None:
    return None if value is None else Path(value)


@dataclass
class TrainOptions:
    """What one training run is asked to do (``dtwm train``'s options, typed)."""

    clips: Path
    """Clip cache written by ``dtwm clips``."""
    out: Path
    """Run folder: the final checkpoint and the training log."""
    config: str | None = None
    """tiny | full | a DTWMConfig JSON path (None: the ``resume`` checkpoint's config, else tiny)."""
    variant: str | None = None
    """Tactile pathway variant overriding the config's (a registered name; None: the config's)."""
    split: str = keys.SPLIT_TRAIN
    """Clip list under ``<clips>/splits/`` ('all' = every clip)."""
    steps: int | None = None
    """Total optimizer steps (``TrainConfig.max_steps``; None: the config's)."""
    batch_size: int | None = None
    """Clips per process per step (None: the config's)."""
    lr: float | None = None
    """Learning rate (None: the config's)."""
    seed: int | None = None
    """Seed of the data, K, timestep and noise draws (None: the config's)."""
    log_every: int | None = None
    """Steps between log lines (None: the config's)."""
    save_every: int | None = None
    """Steps between checkpoints (None: the config's)."""
    resume: Path | None = None
    """Checkpoint to continue (parameters, optimizer, step)."""
    init: Path | None = None
    """Checkpoint whose trained parameters start a new run at step 0."""
    stats: Path | None = None
    """channel_stats.json (None: the checkpoint's, the clip cache's, else computed)."""
    transformer: Path | None = None
    """Original-format Wan2.2-Fun-5B-InP folder for the backbone (None: random backbone)."""
    vae: Path | None = None
    """Wan2.2_VAE.pth overriding the config's codec path."""
    text_encoder: Path | None = None
    """umt5-xxl folder overriding the config's text encoder path."""
    latent_cache: Path | None = None
    """Folder persisting per-clip encodings (None: memory only)."""
    max_clips: int | None = None
    """Train on at most this many clips (None: all of the split)."""
    heldout: Path | None = None
    """Clip cache of unseen episodes for the held-out check (None: no check)."""
    heldout_clips: int = 8
    """Clips of ``heldout`` to score."""
    windows: str = "clips"
    """Training samples: 'clips' (the cached clips, starts 0, 49, 98, ...) or 'sliding' (windows at
    any start frame of the training episodes, from a per-episode latent cache)."""
    window_stride: int = 1
    """Start-frame stride of sliding windows: 1 (4 codec phases cached), 2 or 4 (one phase)."""
    levers: str = "fast"
    """CPU loop settings: 'fast' (``TrainLevers.fast()``) or 'default' (torch's per-parameter loops)."""
    max_minutes: float | None = None
    """Stop (with the last step's check and a resumable save) after this much training time
    (None: at ``steps``); continue later with ``resume``."""
    checkpoint_minutes: float | None = None
    """Also save a resumable checkpoint to ``<out>/checkpoints/last`` this often (None: never)."""
    no_progress: bool = False
    """No progress bars."""
    motion: Path | None = None
    """Checkpoint folder holding the motion layer a ``ModelConfig.anchor = 'motion'`` model trains on
    top of (None: the first of ``resume``, ``init``, ``out`` that has one); ignored for 'held'."""

    def __post_init__(self):
        for name in ("clips", "out", "resume", "init", "stats", "transformer", "vae", "text_encoder",
                     "latent_cache", "heldout", "motion"):
            setattr(self, name, _path(getattr(self, name)))
        check(self.clips is not None and self.out is not None, "TrainOptions", "clips and out are required")
        for name in ("steps", "batch_size", "log_every", "save_every", "max_clips"):
            value = getattr(self, name)
            check(value is None or value >= 1, f"TrainOptions.{name}", f"must be >= 1, got {value!r}")
        check(self.lr is None or self.lr > 0, "TrainOptions.lr", f"must be > 0, got {self.lr!r}")
        check(self.windows in ("clips", "sliding"), "TrainOptions.windows",
              f"must be 'clips' or 'sliding', got {self.windows!r}")
        check(self.window_stride in (1, 2, 4), "TrainOptions.window_stride",
              f"must be 1, 2 or 4, got {self.window_stride!r}")
        check(self.levers in ("fast", "default"), "TrainOptions.levers",
              f"must be 'fast' or 'default', got {self.levers!r}")
        for name in ("max_minutes", "checkpoint_minutes"):
            value = getattr(self, name)
            check(value is None or value > 0, f"TrainOptions.{name}", f"must be > 0, got {value!r}")
        check(self.heldout_clips >= 1, "TrainOptions.heldout_clips", f"must be >= 1, got {self.heldout_clips!r}")

    @classmethod
    def from_namespace(cls, ns) -> "TrainOptions":
        """The options of ``dtwm train``'s parsed command line (or any object with the fields)."""
        return cls(**{f.name: getattr(ns, f.name) for f in dataclasses.fields(cls) if hasattr(ns, f.name)})


def resolve_config(args: TrainOptions):
    """DTWMConfig from ``config`` / ``resume``, with the options' overrides applied."""
    from dtwm_model.checkpoint import read_config
    from dtwm_model.network.pipeline_config import DTWMConfig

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
    if args.variant is not None:
        cfg.model.tactile = dataclasses.replace(cfg.model.tactile, variant=args.variant)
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
    from dtwm_model.checkpoint import STATS_FILE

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
    from dtwm_model.checkpoint import read_codec_state
    from dtwm_model.network.codec import build_codec
    from dtwm_model.network.inputs import frames_to_tensor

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


def motion_anchor_layer(cfg, args: TrainOptions):
    """The motion layer a ``ModelConfig.anchor = 'motion'`` model trains on top of (None for
    'held'): from ``args.motion`` (a checkpoint folder), else ``resume``, ``init`` or ``out``, the
    first that has one. It must be fitted first (``dtwm train-motion``): each training sample's
    reference is its composite."""
    if cfg.model.anchor != "motion":
        return None
    from dtwm_model.inference.motion import MotionLayer, has_motion

    if args.windows != "clips":
        raise ValueError("model.anchor 'motion' is not supported with sliding windows yet (windows "
                         "'sliding'): each window would need its own motion composite; train on "
                         "clips (windows 'clips') or use anchor 'held'")
    candidates = [args.motion, args.resume, args.init, args.out]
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

    from dtwm_model.checkpoint import MOTION_CONFIG, MOTION_FILE, VISION_CONFIG, VISION_FILE

    if source.resolve() == out.resolve():
        return
    out.mkdir(parents=True, exist_ok=True)
    for name in (MOTION_CONFIG, MOTION_FILE, VISION_CONFIG, VISION_FILE):
        if (source / name).is_file():
            shutil.copy2(source / name, out / name)


def sliding_windows(args: TrainOptions, builder, store, ids: list[str]):
    """``LatentWindows`` over the training clips' episodes when ``args.windows == 'sliding'``."""
    if args.windows == "clips":
        return None
    from .latent_windows import LatentWindows, WindowConfig

    return LatentWindows(builder, store, ids, WindowConfig(stride=args.window_stride))


def _anchor_fn():
    """``dtwm_model.inference.anchoring.motion_anchor``, handed to the InputBuilder (the network
    layer must not import inference)."""
    from dtwm_model.inference.anchoring import motion_anchor

    return motion_anchor


def build_trainer(args: TrainOptions, cfg=None):
    """A ready ``Trainer`` for the options ``args`` (``dtwm train``, ``train_default``)."""
    import torch

    from dtwm_data.clips import ClipStore
    from dtwm_model.assemble import build_network, build_prompt_encoder, load_trained
    from dtwm_model.network.inputs import InputBuilder

    from .train_levers import TrainLevers
    from .trainer import Trainer

    if not isinstance(args, TrainOptions):
        raise TypeError(f"build_trainer: expected TrainOptions, got {type(args).__name__} "
                        f"(convert a command line with TrainOptions.from_namespace)")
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
    text = build_prompt_encoder(cfg, source, "cuda" if cuda else "cpu")
    # float32 weights everywhere; on GPU accelerate's bf16 autocast runs the matmuls in bf16
    # (the paper's "bf16 precision"), with float32 master copies of the trained parameters
    model = build_network(cfg, args.transformer, torch.float32)
    if args.init is not None and args.resume is None:
        load_trained(model, args.init)
    anchored = cfg.model.prediction == "x0_anchored"
    motion = motion_anchor_layer(cfg, args) if anchored else None
    builder = InputBuilder(codec.to("cuda" if cuda else "cpu"), stats, (cfg.height, cfg.width),
                           pathway=model.tactile, anchored=anchored, motion_layer=motion,
                           anchor_ks=tuple(cfg.train.k_choices) if motion is not None else (),
                           anchor_fn=_anchor_fn() if motion is not None else None)
    heldout = heldout_check(args.heldout, args.heldout_clips)
    if heldout is not None:
        heldout.motion_layer = motion
    levers = TrainLevers.fast() if args.levers == "fast" else TrainLevers()
    trainer = Trainer(cfg, model, builder, text, store, ids, args.out, cache_dir=args.latent_cache, stats=stats,
                      heldout=heldout, windows=sliding_windows(args, builder, store, ids), levers=levers)
    if args.resume is not None:
        trainer.resume(args.resume)
    return trainer

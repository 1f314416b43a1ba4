"""``dtwm train``: train DTWM on a clip cache (accelerate).

    dtwm train --config tiny --clips clips/ --out runs/tiny [--steps 3000]
    dtwm train --config full --clips clips/ --out runs/full --transformer Wan2.2-Fun-5B-InP/ \\
        --vae Wan2.2_VAE.pth --text-encoder umt5-xxl/
    # the paper's 2-GPU run (DeepSpeed ZeRO-2, optimizer states offloaded to the CPU):
    accelerate launch --config_file config/accelerate_zero2.yaml -m dtwm_model.commands.train \\
        --config full --clips clips/ --out runs/full --transformer ... --vae ... --text-encoder ...
    dtwm train --resume runs/tiny --clips clips/ --out runs/tiny --steps 6000
    # a long run in sessions: an hour now, resumable saves every 10 minutes, the rest later
    dtwm train --config tiny --clips clips/ --out runs/long --steps 20000 --windows sliding \
        --max-minutes 60 --checkpoint-minutes 10
    dtwm train --resume runs/long --clips clips/ --out runs/long --windows sliding --max-minutes 60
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
import sys
from pathlib import Path

from dtwm_data import keys
from dtwm_data.commands import standalone_main
from dtwm_model.training.build import TrainOptions, build_trainer

from .backbone_args import add_backbone_args


def configure_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=None,
                        help="tiny | full | path to a DTWMConfig JSON (default: the --resume "
                             "checkpoint's config, else tiny)")
    parser.add_argument("--variant", default=None,
                        help="tactile pathway variant: a name registered in dtwm_model.network.variants "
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
    add_backbone_args(parser)
    parser.add_argument("--latent-cache", type=Path, default=None,
                        help="persist per-clip encodings here (default: memory only)")
    parser.add_argument("--max-clips", type=int, default=None, help="use at most this many training clips")
    parser.add_argument("--heldout", type=Path, default=None,
                        help="clip cache of unseen episodes for the held-out check against the held "
                             "frame (every TrainConfig.eval_every steps; picks the sampler mode)")
    parser.add_argument("--heldout-clips", type=int, default=8, help="clips of --heldout to score")
    parser.add_argument("--motion", type=Path, default=None,
                        help="checkpoint folder holding the motion layer a motion-anchored config "
                             "(model.anchor 'motion') trains on (default: --resume, --init or --out, "
                             "the first that has one)")
    parser.add_argument("--windows", choices=("clips", "sliding"), default="clips",
                        help="training samples: the cached clips (starts 0, 49, 98, ...) or sliding "
                             "windows at any start frame of the training episodes, composed from a "
                             "per-episode latent cache (groupwise codecs: the tiny PCA codec)")
    parser.add_argument("--window-stride", type=int, default=1,
                        help="start-frame stride of --windows sliding: 1 (any frame, 4 codec phases "
                             "cached), 2 or 4 (one phase, a quarter of the memory)")
    parser.add_argument("--levers", choices=("fast", "default"), default="fast",
                        help="CPU loop settings (TrainLevers): fast = foreach AdamW and EMA (same "
                             "update to float rounding), default = torch's per-parameter loops")
    parser.add_argument("--max-minutes", type=float, default=None,
                        help="stop (with the last step's check and a resumable save) after this much "
                             "training time; continue later with --resume <out>")
    parser.add_argument("--checkpoint-minutes", type=float, default=None,
                        help="also save a resumable checkpoint to <out>/checkpoints/last every this "
                             "many minutes (survives a crash or a killed job)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    try:
        options = TrainOptions.from_namespace(args)
        trainer = build_trainer(options)
    except (FileNotFoundError, ValueError) as exc:
        raise SystemExit(f"dtwm train: {exc}") from None
    progress = not options.no_progress
    n = len(trainer.clip_ids)
    print(f"training {trainer.cfg.name} on {n} clips -> {args.out} "
          f"(steps {trainer.state.step}..{trainer.tc.max_steps}, device {trainer.accelerator.device})")
    trainer.pre_encode(progress=progress)
    minutes, every = options.max_minutes, options.checkpoint_minutes
    state = trainer.train(progress=progress, max_seconds=None if minutes is None else minutes * 60,
                          checkpoint_every_s=None if every is None else every * 60)
    print(f"done: step {state.step}, {state.seconds:.1f} s of training; checkpoint {args.out}, "
          f"log {trainer.log.path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return standalone_main("dtwm train", __doc__, configure_parser, run, argv)


if __name__ == "__main__":  # accelerate launch -m dtwm_model.commands.train ...
    sys.exit(main())

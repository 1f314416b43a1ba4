"""The options naming the Wan2.2 weights outside a checkpoint, shared by ``dtwm train``,
``dtwm predict`` and ``dtwm eval``: the frozen backbone of the full config, which a LoRA
checkpoint does not hold, and its VAE and text encoder when the config does not name them."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_backbone_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--transformer", type=Path, default=None,
                        help="original-format Wan2.2-Fun-5B-InP folder (full config: training and LoRA checkpoints)")
    parser.add_argument("--vae", type=Path, default=None,
                        help="Wan2.2_VAE.pth (full config; default: the one the config names)")
    parser.add_argument("--text-encoder", type=Path, default=None,
                        help="umt5-xxl folder (full config; default: the one the config names)")


def backbone_paths(args: argparse.Namespace) -> dict[str, Path | None]:
    """The options of :func:`add_backbone_args` as ``Predictor.from_checkpoint`` keywords."""
    return {"transformer_path": args.transformer, "vae_path": args.vae,
            "text_encoder_path": args.text_encoder}

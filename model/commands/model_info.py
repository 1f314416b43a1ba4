"""``dtwm model-info``: parameter counts per group of a model config, as JSON.

At full size on the meta device (no memory) the counts must be the paper's: transformer
5,001,016,512; patch embedding 1,821,696; injector 47,232,000; LoRA 164,261,888 over 306
modules. The tactile embedding is 1,038,336 here against the paper's 4,349,725; see
``dtwm_model.network.tactile`` for why. The counts: ``dtwm_model.network.loading.model_info``.
"""

from __future__ import annotations

import argparse
import json
import sys


def configure_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default="full",
                        help="model preset (full, tiny) or a ModelConfig / pipeline JSON file")
    parser.add_argument("--device", default="meta",
                        help="where to build the model; meta (default) needs no memory")
    parser.add_argument("--variant", default=None,
                        help="override the tactile variant of the config (e.g. control)")
    parser.add_argument("--no-lora", action="store_true",
                        help="count before the LoRA adapter is attached")


def run(args: argparse.Namespace) -> int:
    from dtwm_model.network.loading import model_info

    try:
        doc = model_info(args.config, args.device, args.variant, lora=not args.no_lora)
    except (ValueError, KeyError, FileNotFoundError, NotImplementedError) as exc:
        print(f"dtwm model-info: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    p = argparse.ArgumentParser(prog="dtwm model-info")
    configure_parser(p)
    sys.exit(run(p.parse_args()))

"""``dtwm model-info``: parameter counts per group of a model config, as JSON.

At full size on the meta device (no memory) the counts must be the paper's: transformer
5,001,016,512; patch embedding 1,821,696; injector 47,232,000; LoRA 164,261,888 over 306
modules. The tactile embedding is 1,038,336 here against the paper's 4,349,725; see
``dtwm_model.tactile`` for why.
"""

from __future__ import annotations

import argparse
import json
import sys

# Figures of the paper's Table "One recipe for every model" (appendix "Model and training
# details"), printed beside ours so a mismatch is visible at a glance.
PAPER_COUNTS = {
    "transformer": 5_001_016_512,
    "patch_embedding": 1_821_696,
    "tactile_embedding": 4_349_725,
    "injector": 47_232_000,
    "lora": 164_261_888,
    "lora_modules": 306,
    "trainable": 217_665_309,
}


# Table "Each existing visual-tactile world model ..." (appendix "Other visual-tactile world
# models"); DTWM / control / the ablated inputs share 4,349,725 + 47,232,000.
PAPER_TACTILE = {
    "dtwm": 51_581_725,
    "touchworld": 51_581_725,
    "vtwm": 23_236_381,
    "feelworld": 51_597_090,
}


def configure_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default="full",
                        help="model preset (full, tiny) or a ModelConfig / pipeline JSON file")
    parser.add_argument("--device", default="meta",
                        help="where to build the model; meta (default) needs no memory")
    parser.add_argument("--variant", default=None,
                        help="override the tactile variant of the config (e.g. control)")
    parser.add_argument("--no-lora", action="store_true",
                        help="count before the LoRA adapter is attached")


def model_info(config: str = "full", device: str = "meta", variant: str | None = None,
               lora: bool = True) -> dict:
    """The JSON document ``dtwm model-info`` prints."""
    import dataclasses

    from ..config import load_model_config
    from ..loading import apply_lora, build_model, parameter_counts

    cfg = load_model_config(config)
    if variant is not None:
        cfg = dataclasses.replace(cfg, tactile=dataclasses.replace(cfg.tactile, variant=variant))
    model = build_model(cfg, device=device)
    if lora:
        apply_lora(model, cfg.lora)
    counts = parameter_counts(model)
    total = counts["transformer"] + counts["lora"] + counts["tactile_total"]
    doc = {
        "config": cfg.name,
        "variant": cfg.tactile.variant,
        "device": device,
        "lora_rank": cfg.lora.rank,
        "counts": counts,
        "total": total,
        # The paper's "4.35 %" divides by the transformer alone; so does this.
        "trainable_fraction_of_transformer": counts["trainable"] / counts["transformer"],
    }
    doc["tactile_by_variant"] = tactile_by_variant(cfg)
    if cfg.name == "full":
        doc["paper"] = PAPER_COUNTS
        doc["paper_tactile_by_variant"] = PAPER_TACTILE
    return doc


def tactile_by_variant(cfg) -> dict[str, int]:
    """Tactile parameters (embedding + injector or token encoder) of every implemented
    variant at this config's width, built on the meta device."""
    import dataclasses

    import torch

    from ..variants import build_tactile_pathway, variant_names

    out = {}
    for name in variant_names():
        with torch.device("meta"):
            p = build_tactile_pathway(dataclasses.replace(cfg.tactile, variant=name),
                                      cfg.transformer.inner_dim)
        out[name] = sum(x.numel() for x in p.parameters())
    return out


def run(args: argparse.Namespace) -> int:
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

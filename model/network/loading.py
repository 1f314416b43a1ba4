"""Building DTWM: Wan2.2-Fun-5B-InP from its original-format folder, channel extension, LoRA.

The pretrained folder is the one the Wan / VideoX-Fun releases ship (``config.json`` with
``in_dim`` 100, ``dim``, ``num_heads``, ``num_layers``, ... and ``*.safetensors`` with Wan key
names such as ``blocks.0.self_attn.q.weight``, ``head.head.weight``, ``time_projection.1.weight``).
Keys are renamed by diffusers' own converter (``convert_wan_transformer_to_diffusers``), the
pretrained 2z + 4 input channels are copied and the z hand-skeleton channels appended as zeros,
so the extended model equals the pretrained one at initialisation.

Trained parameters (appendix "Trained parameters"): LoRA (peft) on every ``nn.Linear`` of the
transformer (306 at full size), dense patch embedding and tactile pathway, the rest frozen.
``LoRAConfig(rank=0)`` instead trains the whole transformer densely (the tiny preset).

Parameter counts per group (``parameter_counts``) and the ``dtwm model-info`` document
(``model_info``, with the paper's figures beside ours) are here too.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import torch
from accelerate import init_empty_weights
from torch import nn

from .config import LoRAConfig, ModelConfig, load_model_config
from .dtwm import DTWMTransformer
from .library_imports import WanTransformer3DModel
from .tensor_files import read_safetensors
from .variants import build_tactile_pathway, variant_names

WAN_CONFIG = "config.json"
PRETRAINED_NAME = "Wan2.2-Fun-5B-InP"
# original config key -> (ModelConfig field path, default when the file omits it)
_ORIGINAL_FIELDS = {
    "num_layers": ("transformer.num_layers", None),
    "num_heads": ("transformer.num_attention_heads", None),
    "ffn_dim": ("transformer.ffn_dim", None),
    "freq_dim": ("transformer.freq_dim", 256),
    "text_dim": ("transformer.text_dim", 4096),
    "out_dim": ("latent_channels", None),
}


def _missing(folder: Path, what: str) -> FileNotFoundError:
    return FileNotFoundError(
        f"{PRETRAINED_NAME} weights: {what}. Put the original-format release (its {WAN_CONFIG} "
        f"and diffusion_pytorch_model*.safetensors, as published by alibaba-pai) in {folder}/")


def read_wan_original_config(folder: str | Path) -> dict:
    """The original ``config.json`` as a dict (errors name the file)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise _missing(folder, f"folder {folder} does not exist")
    path = folder / WAN_CONFIG
    if not path.is_file():
        raise _missing(folder, f"{path} is missing")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from exc
    for key in ("dim", "num_heads", "num_layers", "in_dim"):
        if key not in data:
            raise ValueError(f"{path}: field {key!r} missing (is this an original-format Wan "
                             f"config? diffusers-format folders are not supported here)")
    return data


def check_original_config(data: dict, cfg: ModelConfig, source: str = WAN_CONFIG) -> None:
    """Raise if the checkpoint's shape differs from ``cfg`` (names the field)."""
    t = cfg.transformer
    found = {"dim": data["dim"], "in_dim": data["in_dim"]}
    want = {"dim": t.inner_dim, "in_dim": cfg.pretrained_in_channels}
    for key, (path, default) in _ORIGINAL_FIELDS.items():
        obj = cfg
        for part in path.split("."):
            obj = getattr(obj, part)
        found[key], want[key] = data.get(key, default if default is not None else obj), obj
    if "patch_size" in data:
        found["patch_size"], want["patch_size"] = tuple(data["patch_size"]), t.patch_size
    bad = {k: (found[k], want[k]) for k in want if found[k] != want[k]}
    if bad:
        detail = ", ".join(f"{k} = {f} (config wants {w})" for k, (f, w) in bad.items())
        raise ValueError(f"{source}: checkpoint shape does not match model config "
                         f"{cfg.name!r}: {detail}")


def safetensors_files(folder: str | Path) -> list[Path]:
    """The checkpoint's safetensors files (all shards of an index, or every *.safetensors)."""
    folder = Path(folder)
    indexes = sorted(folder.glob("*.safetensors.index.json"))
    if indexes:
        try:
            weight_map = json.loads(indexes[0].read_text()).get("weight_map", {})
        except (OSError, ValueError, AttributeError) as exc:
            raise ValueError(f"{indexes[0]}: not a readable safetensors index ({exc})") from exc
        files = [folder / name for name in sorted(set(weight_map.values()))]
        absent = [f.name for f in files if not f.is_file()]
        if absent:
            raise _missing(folder, f"shard(s) {absent} listed in {indexes[0].name} are missing")
        return files
    files = sorted(folder.glob("*.safetensors"))
    if not files:
        raise _missing(folder, f"no *.safetensors file in {folder}")
    return files


def load_original_state_dict(folder: str | Path) -> dict[str, torch.Tensor]:
    """Every tensor of the folder's safetensors files; a truncated or corrupt file is a
    ValueError naming it."""
    state: dict[str, torch.Tensor] = {}
    for path in safetensors_files(folder):
        state.update(read_safetensors(path))
    return state


def convert_wan_original_state_dict(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Wan key names -> diffusers ``WanTransformer3DModel`` names (diffusers' converter)."""
    from diffusers.loaders.single_file_utils import convert_wan_transformer_to_diffusers

    return convert_wan_transformer_to_diffusers(dict(state))


def extend_patch_embedding(state: dict[str, torch.Tensor], cfg: ModelConfig
                           ) -> dict[str, torch.Tensor]:
    """Append z zero input channels (the hand skeleton) to ``patch_embedding.weight``."""
    w = state["patch_embedding.weight"]  # (d, 2z + 4, pt, ph, pw)
    if w.shape[1] != cfg.pretrained_in_channels:
        raise ValueError(f"patch_embedding.weight has {w.shape[1]} input channels, expected "
                         f"{cfg.pretrained_in_channels} (2 z + 4)")
    extra = w.new_zeros(w.shape[0], cfg.in_channels - w.shape[1], *w.shape[2:])
    out = dict(state)
    out["patch_embedding.weight"] = torch.cat([w, extra], dim=1)  # (d, 3z + 4, pt, ph, pw)
    return out


def load_wan_transformer(folder: str | Path, cfg: ModelConfig,
                         dtype: torch.dtype | None = None) -> WanTransformer3DModel:
    """The pretrained transformer, converted to diffusers and extended to 3z + 4 channels."""
    folder = Path(folder)
    check_original_config(read_wan_original_config(folder), cfg, str(folder / WAN_CONFIG))
    state = extend_patch_embedding(convert_wan_original_state_dict(
        load_original_state_dict(folder)), cfg)
    # Parameters on meta, buffers (rotary tables) real; the checkpoint tensors are assigned.
    with init_empty_weights():
        model = WanTransformer3DModel(**cfg.diffusers_kwargs())
    expected = set(model.state_dict())
    missing, unexpected = sorted(expected - set(state)), sorted(set(state) - expected)
    if missing or unexpected:
        raise ValueError(f"{folder}: checkpoint keys do not match the Wan2.2 transformer: "
                         f"missing {missing[:8]}{'...' if len(missing) > 8 else ''}, "
                         f"unexpected {unexpected[:8]}{'...' if len(unexpected) > 8 else ''}")
    model.load_state_dict(state, strict=True, assign=True)
    if dtype is not None:
        model.to(dtype)
    return model


def build_model(cfg: ModelConfig, pretrained: str | Path | None = None,
                dtype: torch.dtype | None = None, device: torch.device | str | None = None
                ) -> DTWMTransformer:
    """DTWM with a fresh (zero-initialised) tactile pathway.

    ``pretrained``: the original-format Wan2.2-Fun-5B-InP folder, or None for a random
    transformer (tiny preset; skeleton channels still zeroed). ``device="meta"`` builds
    without memory (parameter counting).
    """
    if pretrained is not None:
        transformer = load_wan_transformer(pretrained, cfg, dtype)
        model = DTWMTransformer(cfg, transformer)
    elif device is not None and str(device) == "meta":
        with torch.device("meta"):
            model = DTWMTransformer(cfg)
    else:
        model = DTWMTransformer(cfg)
    if dtype is not None:
        model.to(dtype)
    if device is not None and str(device) != "meta":
        model.to(device)
    return model


# ------------------------------------------------------------------------------ LoRA
def lora_target_modules(transformer: nn.Module) -> list[str]:
    """Names of every nn.Linear of the transformer (306 at full size)."""
    return [name for name, mod in transformer.named_modules()
            if isinstance(mod, nn.Linear) and "lora_" not in name]


def has_lora(model: DTWMTransformer) -> bool:
    return any("lora_" in n for n, _ in model.transformer.named_parameters())


def apply_lora(model: DTWMTransformer, cfg: LoRAConfig | None = None) -> DTWMTransformer:
    """Set up the trainable parameters in place and return the model.

    rank > 0: a peft LoRA adapter ("default") on every transformer nn.Linear; trainable = LoRA,
    patch embedding, tactile pathway; everything else frozen. rank 0: no adapter, the whole
    transformer and the pathway trainable.
    """
    cfg = model.cfg.lora if cfg is None else cfg
    tr = model.transformer
    if cfg.dense:
        tr.requires_grad_(True)
    else:
        from peft import LoraConfig

        if has_lora(model):
            raise RuntimeError("apply_lora: the transformer already has a LoRA adapter")
        tr.add_adapter(LoraConfig(r=cfg.rank, lora_alpha=cfg.alpha, lora_dropout=cfg.dropout,
                                  target_modules=lora_target_modules(tr),
                                  init_lora_weights=True))
        for name, p in tr.named_parameters():
            p.requires_grad_("lora_" in name or name.startswith("patch_embedding."))
    model.tactile.requires_grad_(True)
    return model


def trainable_parameter_groups(model: DTWMTransformer) -> dict[str, list[nn.Parameter]]:
    """Disjoint trainable groups: "lora" (adapter present) or "transformer" (rank 0, all but
    the patch embedding), "patch_embedding", "tactile". A model with neither adapter nor rank 0
    has only the last two."""
    tr = model.transformer
    groups: dict[str, list[nn.Parameter]] = {}
    if has_lora(model):
        groups["lora"] = [p for n, p in tr.named_parameters() if "lora_" in n]
    elif model.cfg.lora.dense:
        groups["transformer"] = [p for n, p in tr.named_parameters()
                                 if not n.startswith("patch_embedding.")]
    groups["patch_embedding"] = list(tr.patch_embedding.parameters())
    groups["tactile"] = list(model.tactile.parameters())
    return groups


def _trainable_names(model: DTWMTransformer) -> list[str]:
    ids = {id(p) for ps in trainable_parameter_groups(model).values() for p in ps}
    return [n for n, p in model.named_parameters() if id(p) in ids]


def trainable_state_dict(model: DTWMTransformer) -> dict[str, torch.Tensor]:
    """Only the trained parameters, by ``model.named_parameters()`` name (for checkpoints)."""
    params = dict(model.named_parameters())
    return {n: params[n].detach() for n in _trainable_names(model)}


_OBSERVED_KEY = "embedding.observed.weight"


def upgrade_legacy_state(state: dict[str, torch.Tensor], names: set[str]
                         ) -> dict[str, torch.Tensor]:
    """Checkpoints written before the observed-frame embedding moved into the shared tactile
    embedding: VT-WM's pathway-level ``observed.weight`` is renamed; the other variants had no
    such term, and a zero one computes exactly what they computed."""
    out = dict(state)
    for n in names:
        if not n.endswith(_OBSERVED_KEY) or n in out:
            continue
        prefix = n[: -len(_OBSERVED_KEY)]
        if prefix + "observed.weight" in out:
            out[n] = out.pop(prefix + "observed.weight")
        elif prefix + "embedding.hand.weight" in out:  # (2, d), the observed term's shape
            out[n] = torch.zeros_like(out[prefix + "embedding.hand.weight"])
    return out


def load_trainable_state_dict(model: DTWMTransformer, state: dict[str, torch.Tensor],
                              source: str = "checkpoint") -> None:
    """Copy a ``trainable_state_dict`` back; key or shape mismatches raise naming them."""
    names = set(_trainable_names(model))
    state = upgrade_legacy_state(state, names)
    missing, unexpected = sorted(names - set(state)), sorted(set(state) - names)
    if missing or unexpected:
        raise ValueError(f"{source}: trained parameters do not match the model: missing "
                         f"{missing[:6]}, unexpected {unexpected[:6]}")
    params = dict(model.named_parameters())
    with torch.no_grad():
        for n in names:
            if params[n].shape != state[n].shape:
                raise ValueError(f"{source}: {n} has shape {tuple(state[n].shape)}, model "
                                 f"{tuple(params[n].shape)}")
            params[n].copy_(state[n])


def parameter_counts(model: DTWMTransformer) -> dict[str, int]:
    """Parameter counts per group (model-info). ``transformer`` excludes LoRA weights."""
    tr = model.transformer
    counts = {
        "transformer": sum(p.numel() for n, p in tr.named_parameters() if "lora_" not in n),
        "patch_embedding": sum(p.numel() for p in tr.patch_embedding.parameters()),
    }
    tactile = {k: sum(p.numel() for p in ps)
               for k, ps in model.tactile.parameter_groups().items()}
    counts.update(tactile)
    counts["tactile_total"] = sum(tactile.values())
    counts["lora"] = sum(p.numel() for n, p in tr.named_parameters() if "lora_" in n)
    counts["lora_modules"] = sum(1 for _, m in tr.named_modules()
                                 if hasattr(m, "lora_A") and len(getattr(m, "lora_A")) > 0)
    counts["trainable"] = sum(p.numel() for ps in trainable_parameter_groups(model).values()
                              for p in ps)
    return counts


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


def model_info(config: str = "full", device: str = "meta", variant: str | None = None,
               lora: bool = True) -> dict:
    """The JSON document ``dtwm model-info`` prints: parameter counts per group of the model
    ``config`` (a preset name or a JSON file) built on ``device``, beside the paper's."""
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
    out = {}
    for name in variant_names():
        with torch.device("meta"):
            p = build_tactile_pathway(dataclasses.replace(cfg.tactile, variant=name),
                                      cfg.transformer.inner_dim)
        out[name] = sum(x.numel() for x in p.parameters())
    return out

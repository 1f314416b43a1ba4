"""Typed configs of the DTWM network: backbone, tactile pathway, LoRA, and their union.

``ModelConfig.preset("full")`` is the paper's model (appendix "Model and training details":
Wan2.2-TI2V-5B shape, 148 input channels, injection after blocks {0, 6, 12, 18, 24}, LoRA rank
64 / scale 64). ``ModelConfig.preset("tiny")`` uses the same classes at a size that trains on two
CPU cores. Every config round-trips through JSON (``to_json`` / ``from_json``) and is validated
in ``__post_init__`` so a bad file fails when it is read, naming the field (the shared base:
``dtwm_data.config_base.ConfigBase``).

The pipeline around the network (codec, text encoder, trainer, sampler) has its own configs in
``dtwm_model.network.pipeline_config``; this module only describes the network.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dtwm_data import keys
from dtwm_data.config_base import ConfigBase
from dtwm_data.config_base import check as _check

PREDICTIONS = ("velocity", "x0_anchored")
ANCHORS = ("held", "motion")
"""What an x0_anchored model's reference latents encode for the predicted frames (``ModelConfig.anchor``)."""


@dataclass
class TransformerConfig(ConfigBase):
    """Shape of the diffusers ``WanTransformer3DModel`` (input/output channels come from
    ``ModelConfig.latent_channels``)."""

    num_layers: int = 30
    """Number of transformer blocks."""
    num_attention_heads: int = 24
    """Attention heads per block."""
    attention_head_dim: int = 128
    """Channels per head; the width d is heads x head_dim (3072 at full size)."""
    ffn_dim: int = 14336
    """Hidden width of each block's feed-forward network."""
    text_dim: int = 4096
    """Width of the text encoder's embeddings (umt5-xxl: 4096)."""
    freq_dim: int = 256
    """Width of the sinusoidal timestep embedding."""
    patch_size: tuple[int, int, int] = (1, 2, 2)
    """Patchifier kernel and stride (t, h, w)."""
    eps: float = 1e-6
    """Epsilon of the block norms."""
    cross_attn_norm: bool = True
    """Affine LayerNorm before the text cross-attention (Wan2.2: on)."""
    qk_norm: str = "rms_norm_across_heads"
    """Query/key normalisation of the attention (Wan2.2: RMS norm across heads)."""
    rope_max_seq_len: int = 1024
    """Length of the precomputed rotary tables per axis."""
    gradient_checkpointing: bool = False
    """Recompute each block in backward (training at full size)."""

    def __post_init__(self) -> None:
        self.patch_size = tuple(int(p) for p in self.patch_size)  # JSON gives a list
        for name in ("num_layers", "num_attention_heads", "attention_head_dim", "ffn_dim",
                     "text_dim", "freq_dim", "rope_max_seq_len"):
            _check(int(getattr(self, name)) > 0, f"TransformerConfig.{name}", "must be positive")
        _check(len(self.patch_size) == 3 and all(p > 0 for p in self.patch_size),
               "TransformerConfig.patch_size", f"need 3 positive ints, got {self.patch_size}")
        _check(self.freq_dim % 2 == 0, "TransformerConfig.freq_dim", "must be even")
        # Wan's rotary split gives h and w 2*(head_dim//6) channels each, t the rest; all even.
        _check(self.attention_head_dim % 2 == 0 and self.attention_head_dim >= 6,
               "TransformerConfig.attention_head_dim", "must be even and >= 6 (rotary split)")
        _check(self.eps > 0, "TransformerConfig.eps", "must be positive")

    @property
    def inner_dim(self) -> int:
        """Token width d."""
        return self.num_attention_heads * self.attention_head_dim


@dataclass
class TactileConfig(ConfigBase):
    """The tactile pathway (paper section "Tactile conditioning at the hands")."""

    variant: str = "dtwm"
    """Which pathway: a name registered in ``dtwm_model.network.variants`` (``variant_names()``: the
    paper's ``dtwm`` and the comparisons of docs/VARIANTS.md, plus any ``register_pathway``)."""
    injection_blocks: tuple[int, ...] = (0, 6, 12, 18, 24)
    """Blocks after which the residual of eq. (2) is added (0-based)."""
    num_channels: tuple[int, int] = (keys.NUM_CHANNELS["left"], keys.NUM_CHANNELS["right"])
    """Standardised channels per hand (left, right) after removing duplicate cells."""
    num_pixel_frames: int = keys.CLIP_FRAMES
    """Pixel frames per clip; size of the learned frame embedding."""
    temporal_group: int = keys.TEMPORAL_GROUP
    """Pixel frames per latent frame after the first (latent 0 = pixel 0)."""
    sigma_train: float = 1.8
    """Footprint width (latent cells) in ``train()`` mode."""
    sigma_eval: float = 3.0
    """Footprint width (latent cells) in ``eval()`` mode; ``set_sigma`` overrides both."""
    footprint_eps: float = 1e-6
    """epsilon of eq. (1): an undetected hand's footprint is 0 / (0 + eps) = 0."""
    cell_offset: float = 0.5
    """Token cell (i, j) sits at (i + offset, j + offset) in grid units, compared with (yH, xW).
    0.5 = cell centres (a hand at y = 0.5 lands between the two middle rows); 0 reproduces a
    literal reading of eq. (1), half a cell up and left."""
    scale: float = 1.0
    """lambda of eq. (2), stored as a buffer; 0 disables the pathway exactly."""
    motion_inputs: bool = False
    """Whether each hand's embedding also reads the motion layer's forecast for that hand:
    its predicted displacement and spread at each predicted latent frame
    (``dtwm_model.network.tactile.HAND_CODE_SIZE`` numbers, ``TactileInputs.motion``), through a
    zero-initialised map, so an untrained map changes nothing. False: configs written before
    the field (their weights have no such map)."""

    def __post_init__(self) -> None:
        self.injection_blocks = tuple(int(b) for b in self.injection_blocks)
        self.num_channels = tuple(int(c) for c in self.num_channels)
        # imported here, not at the top: the variants need torch, and a config is read without it
        from .variants import variant_names

        _check(self.variant in variant_names(), "TactileConfig.variant",
               f"{self.variant!r} is not one of {variant_names()}")
        _check(len(set(self.injection_blocks)) == len(self.injection_blocks)
               and all(b >= 0 for b in self.injection_blocks),
               "TactileConfig.injection_blocks", f"need distinct non-negative block indices, got "
               f"{self.injection_blocks}")
        _check(len(self.num_channels) == 2 and all(c > 0 for c in self.num_channels),
               "TactileConfig.num_channels", f"need (left, right) > 0, got {self.num_channels}")
        _check(self.num_pixel_frames >= 1, "TactileConfig.num_pixel_frames", "must be >= 1")
        _check((self.num_pixel_frames - 1) % self.temporal_group == 0,
               "TactileConfig.num_pixel_frames", f"must be 1 + {self.temporal_group} k")
        _check(self.temporal_group >= 1, "TactileConfig.temporal_group", "must be >= 1")
        _check(self.sigma_train > 0 and self.sigma_eval > 0, "TactileConfig.sigma_train/eval",
               "must be positive")
        _check(self.footprint_eps > 0, "TactileConfig.footprint_eps", "must be positive")
        _check(0.0 <= self.cell_offset <= 1.0, "TactileConfig.cell_offset", "must be in [0, 1]")
        _check(self.scale >= 0, "TactileConfig.scale", "must be >= 0")

    @property
    def num_latent_frames(self) -> int:
        """Latent frames of a full clip (13 for 49 pixel frames)."""
        return 1 + (self.num_pixel_frames - 1) // self.temporal_group


@dataclass
class LoRAConfig(ConfigBase):
    """Adapter on the transformer's nn.Linear modules (peft)."""

    rank: int = 64
    """LoRA rank r. 0 means no adapter: the whole transformer is trained densely (the tiny
    preset, for which no pretrained base exists)."""
    alpha: float = 64.0
    """LoRA scale numerator (peft ``lora_alpha``); the update is (alpha / rank) B A."""
    dropout: float = 0.0
    """Dropout on the adapter's input."""

    def __post_init__(self) -> None:
        _check(self.rank >= 0, "LoRAConfig.rank", "must be >= 0 (0 = dense full finetune)")
        _check(self.alpha > 0, "LoRAConfig.alpha", "must be positive")
        _check(0.0 <= self.dropout < 1.0, "LoRAConfig.dropout", "must be in [0, 1)")

    @property
    def dense(self) -> bool:
        """True when the transformer is finetuned densely instead of through LoRA."""
        return self.rank == 0


@dataclass
class ModelConfig(ConfigBase):
    """The whole DTWM network."""

    name: str = "full"
    """Preset or run name (informational)."""
    latent_channels: int = 48
    """z: channels of the video codec's latents (Wan2.2 VAE: 48). The transformer reads
    3z + 4 channels (noisy, mask, reference, skeleton) and predicts z."""
    mask_channels: int = keys.TEMPORAL_GROUP
    """Observation-mask channels (the mask of 4 pixel frames folded into one latent frame)."""
    chunk_latents: int = keys.CHUNK_LATENTS
    """Latent frames per prediction chunk C."""
    transformer: TransformerConfig = field(default_factory=TransformerConfig)
    """Backbone shape."""
    tactile: TactileConfig = field(default_factory=TactileConfig)
    """Tactile pathway."""
    lora: LoRAConfig = field(default_factory=LoRAConfig)
    """Adapter."""
    prediction: str = "velocity"
    """What the output layer predicts. 'velocity' (the paper: eps - x0, flow matching from
    Wan2.2) or 'x0_anchored': the clean latents minus the anchor, i.e. x0 = reference + output,
    where the reference of every predicted frame encodes frame K repeated. Its output layer is
    zero-initialised, so an untrained model predicts "hold frame K" exactly (``parameterisation``)."""
    anchor: str = "held"
    """What an x0_anchored model predicts on top of (ignored by velocity models): 'held', the
    reference of every predicted frame encodes frame K and the motion layer's composite is
    blended in afterwards away from the hands (every checkpoint written before the field reads
    as this); 'motion', the reference encodes the motion layer's composite (each hand moved by
    its predicted displacement, the camera's sway, ``dtwm_model.inference.anchoring``) and the output is
    composite + dec(x0) - dec(reference) with no guard around the hands, so an untrained model
    returns the motion forecast exactly (it needs the motion layer trained first, ``dtwm
    train-motion``; the sliding-window trainer does not support it yet). The tiny preset keeps
    'held': the anchored pilot (experiments/anchored_pilot/) was negative."""

    def __post_init__(self) -> None:
        if isinstance(self.transformer, dict):
            self.transformer = TransformerConfig(**self.transformer)
        if isinstance(self.tactile, dict):
            self.tactile = TactileConfig(**self.tactile)
        if isinstance(self.lora, dict):
            self.lora = LoRAConfig(**self.lora)
        _check(self.latent_channels > 0, "ModelConfig.latent_channels", "must be positive")
        _check(self.mask_channels > 0, "ModelConfig.mask_channels", "must be positive")
        _check(self.chunk_latents > 0, "ModelConfig.chunk_latents", "must be positive")
        _check(self.prediction in PREDICTIONS, "ModelConfig.prediction",
               f"one of {PREDICTIONS}, got {self.prediction!r}")
        _check(self.anchor in ANCHORS, "ModelConfig.anchor", f"one of {ANCHORS}, got {self.anchor!r}")
        bad = [b for b in self.tactile.injection_blocks if b >= self.transformer.num_layers]
        _check(not bad, "ModelConfig.tactile.injection_blocks",
               f"{bad} outside the {self.transformer.num_layers} blocks")

    # ----------------------------------------------------------------- derived sizes
    @property
    def in_channels(self) -> int:
        """Patch-embedding input channels: noisy z + mask + reference z + skeleton z."""
        return 3 * self.latent_channels + self.mask_channels

    @property
    def pretrained_in_channels(self) -> int:
        """Channels of the pretrained inpainting input layer (noisy + mask + reference)."""
        return 2 * self.latent_channels + self.mask_channels

    @property
    def out_channels(self) -> int:
        return self.latent_channels

    def diffusers_kwargs(self) -> dict[str, Any]:
        """Constructor arguments of diffusers ``WanTransformer3DModel`` for this shape."""
        t = self.transformer
        return dict(
            patch_size=t.patch_size, num_attention_heads=t.num_attention_heads,
            attention_head_dim=t.attention_head_dim, in_channels=self.in_channels,
            out_channels=self.out_channels, text_dim=t.text_dim, freq_dim=t.freq_dim,
            ffn_dim=t.ffn_dim, num_layers=t.num_layers, cross_attn_norm=t.cross_attn_norm,
            qk_norm=t.qk_norm, eps=t.eps, image_dim=None, added_kv_proj_dim=None,
            rope_max_seq_len=t.rope_max_seq_len,
        )

    @classmethod
    def preset(cls, name: str) -> "ModelConfig":
        if name not in PRESETS:
            raise KeyError(f"unknown model preset {name!r}; choose from {sorted(PRESETS)}")
        return PRESETS[name]()


def _full() -> ModelConfig:
    return ModelConfig(name="full")


def _tiny() -> ModelConfig:
    # d = 128 (2 heads x 64); 4 blocks; no pretrained base, so the transformer trains densely.
    return ModelConfig(
        name="tiny",
        latent_channels=64,  # z of the tiny PCA block codec (pipeline_config.DTWMConfig.tiny)
        transformer=TransformerConfig(
            num_layers=4, num_attention_heads=2, attention_head_dim=64, ffn_dim=256,
            text_dim=32, freq_dim=32, rope_max_seq_len=256,
        ),
        tactile=TactileConfig(injection_blocks=(0, 2)),
        lora=LoRAConfig(rank=0, alpha=1.0),
        prediction="x0_anchored",
    )


PRESETS = {"full": _full, "tiny": _tiny}


def load_model_config(name_or_path: str | Path) -> ModelConfig:
    """A preset name, a ModelConfig JSON file, or a pipeline JSON file with a ``model`` section."""
    if str(name_or_path) in PRESETS:
        return ModelConfig.preset(str(name_or_path))
    path = Path(name_or_path)
    if not path.is_file():
        raise FileNotFoundError(
            f"model config {name_or_path!r} is neither a preset ({sorted(PRESETS)}) nor a file")
    data = json.loads(path.read_text())
    if "model" in data and isinstance(data["model"], dict):
        data = data["model"]
    try:
        return ModelConfig.from_dict(data)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{path}: {exc}") from exc

"""Typed configs of everything around the transformer: codec, text encoder, training, sampling.

``DTWMConfig`` composes the core ``ModelConfig`` (transformer, tactile pathway, LoRA; see
``config.py``) with the four configs here into the one object a checkpoint stores as JSON (validation and
the JSON round trip: ``dtwm_data.config_base.ConfigBase``).
Numbers are the paper's (Method; appendix "Model and training details", Table "One recipe";
appendix "Evaluation protocol"). Two presets: ``full`` (Wan2.2-Fun-5B-InP, Wan2.2 VAE,
umt5-xxl, 384 x 512) and ``tiny`` (same classes at toy width, a PCA block codec and a random
UMT5 with a word-hash tokenizer, 96 x 128) that trains on two CPU cores.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dtwm_data import keys
from dtwm_data.config_base import ConfigBase, above, at_least, check_fields, within
from dtwm_data.config_base import check as _check
from dtwm_data.frame_size import HW_PATTERN

from .config import ModelConfig

# Wan2.2 VAE latent normalisation (the 48 per-channel statistics shipped with Wan2.2-TI2V-5B's
# VAE config); encode returns (z - mean) / std so the flow-matching noise is on the right scale.
WAN22_LATENTS_MEAN = (
    -0.2289, -0.0052, -0.1323, -0.2339, -0.2799, 0.0174, 0.1838, 0.1557, -0.1382, 0.0542,
    0.2813, 0.0891, 0.1570, -0.0098, 0.0375, -0.1825, -0.2246, -0.1207, -0.0698, 0.5109,
    0.2665, -0.2108, -0.2158, 0.2502, -0.2055, -0.0322, 0.1109, 0.1567, -0.0729, 0.0899,
    -0.2799, -0.1230, -0.0313, -0.1649, 0.0117, 0.0723, -0.2839, -0.2083, -0.0520, 0.3748,
    0.0152, 0.1957, 0.1433, -0.2944, 0.3573, -0.0548, -0.1681, -0.0667,
)
WAN22_LATENTS_STD = (
    0.4765, 1.0364, 0.4514, 1.1677, 0.5313, 0.4990, 0.4818, 0.5013, 0.8158, 1.0344,
    0.5894, 1.0901, 0.6885, 0.6165, 0.8454, 0.4978, 0.5759, 0.3523, 0.7135, 0.6804,
    0.5833, 1.4146, 0.8986, 0.5659, 0.7069, 0.5338, 0.4889, 0.4917, 0.4069, 0.4999,
    0.6866, 0.4093, 0.5709, 0.6065, 0.6415, 0.4944, 0.5726, 1.2042, 0.5458, 1.6887,
    0.3971, 1.0600, 0.3943, 0.5537, 0.5444, 0.4089, 0.7468, 0.7744,
)
WAN_VAE_FILE = "Wan2.2_VAE.pth"
TRAIN_LOSSES = ("mse", "pixel_l1")
TINY_SHIFT = 3.0  # flow-matching shift of the tiny preset, training and sampling alike
DTYPES = ("float32", "bfloat16", "float16", "float64")


# ---------------------------------------------------------------------------------- codec
@dataclass
class CodecConfig(ConfigBase):
    """The video autoencoder: the Wan2.2 VAE (``kind='wan'``) or the tiny PCA block codec."""

    kind: str = "wan"
    """'wan' (diffusers AutoencoderKLWan in the Wan2.2 shape) or 'pca' (PCABlockCodec)."""
    vae_path: str | None = None
    """Path to the original ``Wan2.2_VAE.pth`` (kind 'wan'); None builds a random VAE (tests)."""
    z_dim: int = 48
    """Latent channels (48 for the Wan2.2 VAE)."""
    temporal_factor: int = keys.TEMPORAL_GROUP
    """Pixel frames per latent frame after the first (1 + 4k grouping)."""
    spatial_factor: int = 16
    """Pixels per latent cell along each axis (16 for Wan2.2: 8x VAE x 2 patch; PCA block size)."""
    base_dim: int = 160
    """Wan VAE encoder width."""
    decoder_base_dim: int = 256
    """Wan VAE decoder width."""
    dim_mult: tuple[int, ...] = (1, 2, 4, 4)
    """Wan VAE width multipliers per resolution level."""
    num_res_blocks: int = 2
    """Wan VAE residual blocks per level."""
    temperal_downsample: tuple[bool, ...] = (False, True, True)
    """Wan VAE temporal downsampling per level (diffusers' spelling)."""
    is_residual: bool = True
    """Wan2.2 residual down/up blocks."""
    patch_size: int = 2
    """Wan2.2 VAE pixel patchify (3 colours x 2 x 2 = 12 input channels)."""
    latents_mean: tuple[float, ...] = WAN22_LATENTS_MEAN
    """Per-channel latent mean (Wan VAE normalisation)."""
    latents_std: tuple[float, ...] = WAN22_LATENTS_STD
    """Per-channel latent std (Wan VAE normalisation)."""
    fit_max_clips: int = 64
    """PCA codec: at most this many training clips feed the basis fit."""
    pca_whiten: bool = True
    """PCA codec: scale each component to unit std (True, the first bundled default) or all
    components by one shared scale (False: latent MSE proportional to pixel MSE)."""
    dtype: str = "float32"
    """Codec compute dtype."""

    def __post_init__(self):
        w = "CodecConfig"
        _check(self.kind in ("wan", "pca"), f"{w}.kind", f"must be 'wan' or 'pca', got {self.kind!r}")
        _check(self.z_dim > 0, f"{w}.z_dim", "must be positive")
        _check(self.temporal_factor == keys.TEMPORAL_GROUP, f"{w}.temporal_factor",
               f"the clip layout needs {keys.TEMPORAL_GROUP} (1 + 4k grouping)")
        _check(self.spatial_factor > 0, f"{w}.spatial_factor", "must be positive")
        _check(self.dtype in DTYPES, f"{w}.dtype", f"one of {DTYPES}")
        if self.kind == "wan":
            _check(len(self.latents_mean) == self.z_dim == len(self.latents_std), f"{w}.latents_mean",
                   f"latents_mean/std need z_dim={self.z_dim} entries")
            _check(min(self.latents_std) > 0, f"{w}.latents_std", "must be positive")
            down = 2 ** (len(self.dim_mult) - 1) * self.patch_size
            _check(self.spatial_factor == down, f"{w}.spatial_factor",
                   f"must equal 2**(len(dim_mult)-1) * patch_size = {down}")
            _check(2 ** sum(self.temperal_downsample) == self.temporal_factor,
                   f"{w}.temperal_downsample", "must downsample time by temporal_factor")
        else:
            _check(self.fit_max_clips > 0, f"{w}.fit_max_clips", "must be positive")


# ----------------------------------------------------------------------------------- text
@dataclass
class TextConfig(ConfigBase):
    """The frozen text encoder: umt5-xxl (``kind='umt5'``) or a tiny random UMT5."""

    kind: str = "umt5"
    """'umt5' (UMT5EncoderModel + tokenizer from ``encoder_path``) or 'tiny' (random init,
    word-hash tokenizer)."""
    encoder_path: str | None = None
    """Local folder of the umt5-xxl encoder in transformers format (config.json + safetensors),
    e.g. ``text_encoder/`` of a Wan2.2 diffusers release."""
    tokenizer_path: str | None = None
    """Tokenizer folder (spiece.model / tokenizer.json); None = ``encoder_path`` or its sibling
    ``tokenizer/``."""
    max_length: int = 512
    """Token context; prompts are padded/truncated to it."""
    dim: int = 4096
    """Encoder width d_model (must equal the transformer's text_dim)."""
    vocab_size: int = 256384
    """Vocabulary size (tiny: buckets of the word-hash tokenizer)."""
    num_layers: int = 24
    """Encoder layers (tiny config only; umt5 reads its own config.json)."""
    num_heads: int = 64
    """Attention heads (tiny config only)."""
    d_kv: int = 64
    """Per-head width (tiny config only)."""
    d_ff: int = 10240
    """Feed-forward width (tiny config only)."""
    seed: int = 0
    """Random-init seed of the tiny encoder (part of its cache identity)."""
    cache_dir: str | None = None
    """Prompt-embedding cache folder; None = ``$DTWM_CACHE`` or ``~/.cache/dtwm/text``."""
    dtype: str = "bfloat16"
    """Encoder compute dtype (embeddings are cached as float32)."""

    def __post_init__(self):
        w = "TextConfig"
        _check(self.kind in ("umt5", "tiny"), f"{w}.kind", f"must be 'umt5' or 'tiny', got {self.kind!r}")
        for name in ("max_length", "dim", "vocab_size", "num_layers", "num_heads", "d_kv", "d_ff"):
            _check(getattr(self, name) > 0, f"{w}.{name}", "must be positive")
        _check(self.dtype in DTYPES, f"{w}.dtype", f"one of {DTYPES}")
        if self.kind == "tiny":
            _check(self.vocab_size >= 16, f"{w}.vocab_size", "tiny tokenizer needs >= 16 ids")


# ------------------------------------------------------------------------------- training
@dataclass
class TrainConfig(ConfigBase):
    """The training recipe (paper Table "One recipe for every model")."""

    learning_rate: float = 3e-5
    """AdamW learning rate (constant after warmup)."""
    betas: tuple[float, float] = (0.9, 0.999)
    """AdamW betas."""
    eps: float = 1e-8
    """AdamW epsilon."""
    weight_decay: float = 0.01
    """AdamW decoupled weight decay."""
    warmup_steps: int = 100
    """Linear warmup length in optimizer steps, then constant."""
    max_grad_norm: float = 1.0
    """Global gradient-norm clip."""
    max_steps: int = 19_300
    """Optimizer steps of a run (one epoch of 38,600 clips at 2 clips per step)."""
    batch_size: int = 1
    """Clips per process per step."""
    num_train_timesteps: int = 1000
    """Flow-matching scheduler training timesteps."""
    shift: float = 12.0
    """Flow-matching timestep shift (same at inference)."""
    k_choices: tuple[int, ...] = keys.TRAIN_K_CHOICES
    """Observed last pixel frame K, drawn uniformly per clip; multiples of 4."""
    weight_observed: float = 0.0
    """Loss weight of the observed latents 0..m."""
    weight_first_chunk: float = 1.0
    """Loss weight of the first predicted chunk m+1..m+C."""
    weight_later: float = 0.2
    """Loss weight of all later latents."""
    hand_weight: float = 5.0
    """Spatial loss weight 1 + hand_weight * H at the ground-truth hands."""
    hand_sigma: float = 2.4
    """Width (std, latent cells) of the unit-peak hand Gaussians in H."""
    mixed_precision: str = "bf16"
    """accelerate mixed precision on GPU ('no', 'bf16', 'fp16'); CPU always runs float32."""
    gradient_checkpointing: bool = True
    """Checkpoint transformer blocks (GPU only; CPU runs are small)."""
    seed: int = 0
    """Seed of K, timestep and noise draws and of data order."""
    log_every: int = 10
    """Steps between training-log lines."""
    save_every: int = 1000
    """Steps between checkpoints (the final step always saves)."""
    negative_prompt_prob: float = 0.0
    """Share of training clips whose instruction is replaced by the negative prompt, so the
    model learns the branch classifier-free guidance contrasts with. 0 for the paper's
    finetune (Wan2.2 was pretrained with guidance); the tiny preset, trained from scratch, uses 0.1."""
    ema_decay: float = 0.0
    """Exponential moving average of the trained weights (diffusers ``EMAModel``, with its
    warm-up min(decay, (1 + n) / (10 + n))); checkpoints then hold the averaged weights. 0 = off
    (the paper's finetune); the tiny preset, trained from scratch, uses 0.999."""
    eval_every: int = 0
    """Steps between held-out checks against "hold frame K" in the training log (needs held-out
    clips, ``Trainer(heldout=...)``); 0 = none."""
    cache_latents: bool = True
    """Encode each clip's video and skeleton once and reuse the latents (codec is frozen)."""
    num_workers: int = 0
    """DataLoader workers."""
    loss: str = "mse"
    """What the predicted latents are scored with: ``mse``, the paper's squared latent error, or
    ``pixel_l1``, the mean absolute error of the decoded pixels of the x0 estimate (PCA codec,
    ``x0_anchored`` prediction only). Squared error is minimised by the conditional mean, which
    averages "the hand stays" and "the hand moves" into a faded hand plus a ghost; absolute
    error is minimised per pixel by the conditional median, which keeps a pixel dark only where
    a hand is more likely than not -- a sharp silhouette (the tiny preset uses it)."""
    mean_sigma_share: float = 0.0
    """Share of training draws at sigma = 1 exactly, the input of the one-step mean prediction
    (the tiny default's sampler mode); the rest follow the shifted schedule, so multi-step
    sampling keeps working. 0 for the paper's recipe."""

    def __post_init__(self):
        w = "TrainConfig"
        _check(self.learning_rate > 0, f"{w}.learning_rate", "must be positive")
        _check(len(self.betas) == 2 and all(0 <= b < 1 for b in self.betas), f"{w}.betas",
               "two values in [0, 1)")
        _check(self.eps > 0 and self.weight_decay >= 0, f"{w}.eps", "eps > 0, weight_decay >= 0")
        _check(self.warmup_steps >= 0 and self.max_steps > 0, f"{w}.max_steps",
               "max_steps > 0, warmup_steps >= 0")
        _check(self.max_grad_norm > 0 and self.batch_size > 0, f"{w}.batch_size",
               "batch_size and max_grad_norm must be positive")
        _check(self.num_train_timesteps > 0 and self.shift > 0, f"{w}.shift", "must be positive")
        _check(len(self.k_choices) > 0, f"{w}.k_choices", "must not be empty")
        for k in self.k_choices:
            _check(k % keys.TEMPORAL_GROUP == 0 and 0 < k < keys.CLIP_FRAMES - 1, f"{w}.k_choices",
                   f"K={k}: must be a positive multiple of {keys.TEMPORAL_GROUP} below "
                   f"{keys.CLIP_FRAMES - 1}")
        _check(min(self.weight_observed, self.weight_first_chunk, self.weight_later) >= 0,
               f"{w}.weight_later", "loss weights must be >= 0")
        _check(self.hand_weight >= 0 and self.hand_sigma > 0, f"{w}.hand_sigma",
               "hand_weight >= 0, hand_sigma > 0")
        _check(self.mixed_precision in ("no", "bf16", "fp16"), f"{w}.mixed_precision",
               "one of 'no', 'bf16', 'fp16'")
        _check(self.log_every > 0 and self.save_every > 0, f"{w}.save_every", "must be positive")
        _check(0.0 <= self.negative_prompt_prob <= 1.0, f"{w}.negative_prompt_prob", "must be in [0, 1]")
        _check(0.0 <= self.ema_decay < 1.0, f"{w}.ema_decay", "must be in [0, 1)")
        _check(self.loss in TRAIN_LOSSES, f"{w}.loss", f"one of {TRAIN_LOSSES}")
        _check(0.0 <= self.mean_sigma_share <= 1.0, f"{w}.mean_sigma_share", "must be in [0, 1]")
        _check(self.eval_every >= 0, f"{w}.eval_every", "must be >= 0")


# ------------------------------------------------------------------------------- sampling
PAPER_SAMPLER = {"num_inference_steps": 30, "guidance_scale": 6.0}
"""The paper's deployment sampler (appendix "Evaluation protocol"): the one home of the sampler
defaults, which ``SamplerConfig``, the node's parameters (and its ``sampler: paper``), the
distillation's teacher and the benchmarks read."""


@dataclass
class SamplerConfig(ConfigBase):
    """Inference (paper appendix "Evaluation protocol", deployment setting and sampling)."""

    num_inference_steps: int = PAPER_SAMPLER["num_inference_steps"]
    """Flow-matching Euler steps."""
    guidance_scale: float = PAPER_SAMPLER["guidance_scale"]
    """Classifier-free guidance scale against the negative prompt (1 disables guidance)."""
    shift: float = 12.0
    """Scheduler shift."""
    negative_prompt: str = keys.NEGATIVE_PROMPT
    """Prompt of the unconditional guidance branch."""
    observed_k: int = keys.OBSERVED_K
    """Last observed pixel frame K (deployment 12: latents 0..3 observed)."""
    footprint_sigma: float | None = None
    """Tactile footprint width (latent cells) at inference; None = the model's
    ``TactileConfig.sigma_eval`` (3.0). Training always uses ``sigma_train`` (1.8)."""
    tactile_scale: float | None = None
    """lambda of eq. (2) at inference; None = the model's ``TactileConfig.scale`` (1.0);
    0 disables the tactile pathway exactly."""
    use_kv_cache: bool = True
    """Compute the observed block's keys/values once per prompt branch and reuse them."""
    batch_guidance: bool = True
    """Run both guidance branches as one batch of 2."""
    seed: int | None = 0
    """Noise seed (None draws from the global generator)."""
    publish_size: str | None = None
    """"HxW" the node publishes an anchored model's frames at by default (its ``frames_size``
    "checkpoint"): frame K at that size plus the upsampled change and motion. None: the model
    resolution. The tiny preset's 144x192 is the largest size whose online latency p90 stays
    under 0.6 s on 2 cores, and the smallest at which online SSIM beats the held frame on
    every seed measured (``benchmarks/online_vs_trivial.py``)."""

    def __post_init__(self):
        w = "SamplerConfig"
        _check(self.publish_size is None or re.fullmatch(HW_PATTERN, str(self.publish_size)),
               f"{w}.publish_size", "must be HxW (e.g. 144x192) or null")
        _check(self.num_inference_steps > 0, f"{w}.num_inference_steps", "must be positive")
        _check(self.guidance_scale >= 0, f"{w}.guidance_scale", "must be >= 0")
        _check(self.shift > 0, f"{w}.shift", "must be positive")
        _check(self.observed_k % keys.TEMPORAL_GROUP == 0 and 0 < self.observed_k < keys.CLIP_FRAMES - 1,
               f"{w}.observed_k", f"must be a positive multiple of {keys.TEMPORAL_GROUP}")
        _check(self.footprint_sigma is None or self.footprint_sigma > 0, f"{w}.footprint_sigma",
               "must be positive (or null)")
        _check(self.tactile_scale is None or self.tactile_scale >= 0, f"{w}.tactile_scale",
               "must be >= 0 (or null)")

    def inference_settings(self, sigma_eval: float, scale: float) -> dict[str, int | float]:
        """The four settings a prediction runs with, where the model's tactile pathway has
        ``sigma_eval`` / ``scale`` (``TactileConfig``): steps, guidance, and the footprint width
        and lambda, a null one meaning the model's own. The one home of that rule: a checkpoint's
        sampler defaults (``checkpoint.sampler_settings``, the node's parameter defaults) and
        ``Predictor.apply_sampler_settings`` (the live model) both come from here."""
        return {
            "num_inference_steps": int(self.num_inference_steps),
            "guidance_scale": float(self.guidance_scale),
            "footprint_sigma": float(sigma_eval if self.footprint_sigma is None else self.footprint_sigma),
            "tactile_scale": float(scale if self.tactile_scale is None else self.tactile_scale),
        }


# ------------------------------------------------------------------------------- complete
@dataclass
class DTWMConfig(ConfigBase):
    """Everything a checkpoint needs to rebuild the pipeline: model + codec + text + recipes."""

    name: str = "full"
    """Preset name or a free label."""
    model: ModelConfig = field(default_factory=lambda: ModelConfig.preset("full"))
    """Transformer, tactile pathway and LoRA (core config)."""
    codec: CodecConfig = field(default_factory=CodecConfig)
    """Video autoencoder."""
    text: TextConfig = field(default_factory=TextConfig)
    """Text encoder."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """Training recipe."""
    sampler: SamplerConfig = field(default_factory=SamplerConfig)
    """Inference settings."""
    height: int = keys.MODEL_H
    """Model frame height in pixels."""
    width: int = keys.MODEL_W
    """Model frame width in pixels."""

    def __post_init__(self):
        w = "DTWMConfig"
        cell = self.codec.spatial_factor * self.patch_hw[0], self.codec.spatial_factor * self.patch_hw[1]
        _check(self.height % cell[0] == 0 and self.width % cell[1] == 0, f"{w}.height",
               f"{self.height}x{self.width} must be divisible by codec x patch = {cell}")
        _check(self.text.dim == self.model.transformer.text_dim, f"{w}.text.dim",
               f"must equal model.transformer.text_dim = {self.model.transformer.text_dim}")
        z = self.model.latent_channels
        _check(self.codec.z_dim == z, f"{w}.codec.z_dim", f"must equal model.latent_channels = {z}")
        if self.train.loss == "pixel_l1":  # the pixel error of a latent error is linear only there
            _check(self.codec.kind == "pca" and self.model.prediction == "x0_anchored", f"{w}.train.loss",
                   "'pixel_l1' needs the PCA codec and x0_anchored prediction")

    @property
    def patch_hw(self) -> tuple[int, int]:
        """Transformer patch (height, width) in latent cells."""
        patch = self.model.transformer.patch_size
        return int(patch[1]), int(patch[2])

    @property
    def latent_hw(self) -> tuple[int, int]:
        """Latent grid (h, w) of one frame."""
        f = self.codec.spatial_factor
        return self.height // f, self.width // f

    @property
    def token_hw(self) -> tuple[int, int]:
        """Transformer token grid (h, w) of one latent frame."""
        h, w = self.latent_hw
        return h // self.patch_hw[0], w // self.patch_hw[1]

    @classmethod
    def full(cls) -> "DTWMConfig":
        """The paper's configuration (Wan2.2-Fun-5B-InP, Wan2.2 VAE, umt5-xxl, 384 x 512)."""
        return cls(name="full")

    @classmethod
    def tiny(cls) -> "DTWMConfig":
        """Same classes at toy size for 2 CPU cores, trained from scratch on the synthetic corpus.

        * Codec: unwhitened PCA blocks (8 x 8 pixels x 4 frames -> 64 numbers), 96 x 128 frames
          -> 12 x 16 latents -> 6 x 8 tokens. Round trip at this resolution: +10.9 dB PSNR and
          +0.30 SSIM over the held frame on held-out clips (``benchmarks/codec_vs_held.py``).
        * Anchored x0 prediction (``parameterisation``): the output is the change from frame K,
          zero at initialisation; shift 3 (a quarter of the draws below sigma 0.5, where detail
          forms; the paper's 12 left 7.6 %); K in {8, 12, 16} (deployment uses 12); equal loss
          weight on both predicted chunks (the pixel metrics average all 36 frames) and no extra
          weight at the hands: that weight sits at the *future* hand positions, so it biases a
          mean prediction towards dark hands wherever a hand may go, and it made background
          errors count a sixth (pilot: the model beat the held frame near the hands and lost
          twice the held frame's error on the background); EMA 0.999;
          a held-out check every 250 steps. The mean (1 step) and sampled (20 steps) modes are
          compared at the end of ``train_default`` and the better one is stored here.
        * Random 2-layer UMT5 (width = the tiny transformer's text_dim) with a 32-token context.
          The loss Gaussian width is halved with the latent grid (1.2 cells).

        Larger learning rate (1e-3) than the paper's finetune, 10 % negative-prompt clips, and
        guidance 1.0 at inference: a tiny model has no trained guidance behaviour for CFG 6 to
        amplify (``--guidance 6`` still works)."""
        model = ModelConfig.preset("tiny")
        text_dim = model.transformer.text_dim
        return cls(
            name="tiny",
            model=model,
            codec=CodecConfig(kind="pca", z_dim=model.latent_channels,
                              spatial_factor=8, dtype="float32", pca_whiten=False),
            text=TextConfig(kind="tiny", max_length=32, dim=text_dim, vocab_size=1024, num_layers=2,
                            num_heads=2, d_kv=16, d_ff=64, dtype="float32"),
            train=TrainConfig(max_steps=3000, hand_sigma=1.2, log_every=25, save_every=500,
                              learning_rate=1e-3, warmup_steps=100, negative_prompt_prob=0.1,
                              shift=TINY_SHIFT, k_choices=(8, 12, 16), weight_later=1.0, hand_weight=0.0,
                              ema_decay=0.999, eval_every=250),
            sampler=SamplerConfig(guidance_scale=1.0, shift=TINY_SHIFT, num_inference_steps=1,
                                  publish_size="144x192"),
            height=96,
            width=128,
        )

    @classmethod
    def preset(cls, name: str) -> "DTWMConfig":
        """'full', 'tiny', or a path to a DTWMConfig JSON file (``config.json`` of a checkpoint)."""
        if name in ("full", "tiny"):
            return getattr(cls, name)()
        path = Path(name)
        if path.is_dir():
            path = path / "config.json"
        if not path.is_file():
            raise FileNotFoundError(f"--config {name!r}: neither 'full', 'tiny' nor a config file")
        return cls.from_json(path)


@dataclass
class DistillConfig(ConfigBase):
    """How a student is distilled (stored in ``student.json``)."""

    teacher_steps: int = PAPER_SAMPLER["num_inference_steps"]
    """Euler steps of the teacher run that makes each target (the paper's deployment count)."""
    guidance_scale: float = 1.0
    """Teacher's classifier-free guidance scale, folded into the student (1 = none; paper 6.0)."""
    student_steps: tuple[int, ...] = (1, 2, 4)
    """Few-step schedules the student is trained for: their sigma levels are the training sigmas."""
    learning_rate: float = 2e-4
    """AdamW learning rate (the student starts from the teacher, so small)."""
    batch_size: int = 2
    """Targets per optimizer step."""
    max_steps: int = 200
    """Optimizer steps in all (a resumed run continues to this count)."""
    draws_per_window: int = 2
    """Noise draws (teacher targets) per training window."""
    max_grad_norm: float = 1.0
    """Global gradient-norm clip."""
    save_every: int = 50
    """Write the student and the resume state every this many steps (and at the end)."""
    seed: int = 0
    """Seed of the noise draws and of the batch order."""

    def __post_init__(self):
        self.student_steps = tuple(int(s) for s in self.student_steps)
        check_fields(self, {
            **at_least(self, 1, "teacher_steps", "batch_size", "max_steps", "draws_per_window", "save_every"),
            "guidance_scale": (np.isfinite(self.guidance_scale) and self.guidance_scale >= 0,
                               "must be finite and >= 0"),
            "student_steps": (bool(self.student_steps) and all(s >= 1 for s in self.student_steps),
                              "must be one or more step counts >= 1"),
            **within(self, 0, 1, "learning_rate", closed="neither"), **above(self, 0, "max_grad_norm"),
        })

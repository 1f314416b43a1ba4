"""Training DTWM: flow-matching objective with the paper's loss weights, and the accelerate loop.

Objective (appendix "Model and training details"; the Wan / VideoX-Fun recipe): per clip, a
timestep index is drawn uniformly from the 1000 training steps of a
``FlowMatchEulerDiscreteScheduler`` with ``TrainConfig.shift`` (the paper's 12 skews sigma towards
noise; the tiny preset uses 3), giving
sigma s and timestep t = 1000 s; x_t = (1 - s) x0 + s eps and the model predicts the velocity
eps - x0 (``ModelConfig.prediction = 'velocity'``). An ``x0_anchored`` model (tiny preset) is
trained on the clean latents instead: its estimate reference + output against x0, with the same
weights (``parameterisation``). Observed latents 0..m are fed clean (the model runs them at
timestep 0).

Loss weights ("Loss weighting"): over latent frames 0 on the observed latents 0..m, 1 on the
first predicted chunk m+1..m+C, 0.2 on the later ones; spatially x (1 + 5 H), H the maximum
over both hands of a unit-peak Gaussian (std 2.4 latent cells) at the ground-truth hand
location of that latent frame (the tiny preset sets that hand weight to 0, see
``DTWMConfig.tiny``). The loss is the weighted mean sum(w (v - v_hat)^2) / (z sum(w)),
so the reweighting moves emphasis without changing the loss scale with K. ``TrainConfig.loss =
'pixel_l1'`` (PCA codec, x0 models) scores the decoded pixels with absolute error instead, and
``TrainConfig.mean_sigma_share`` puts a share of the draws at sigma 1 (both measured as
pilots against the MSE default; neither is the preset's).

Loop: AdamW (3e-5, betas (0.9, 0.999), eps 1e-8, wd 0.01) over the trainable groups only,
100-step linear warmup then constant, global-norm clip 1.0, bf16 autocast and gradient
checkpointing on GPU, through ``accelerate`` (``config/`` ships the paper's 2-GPU DeepSpeed
ZeRO-2 CPU-offload setup). K is drawn uniformly from ``TrainConfig.k_choices`` per clip.

Samples are the cached clips (starts 0, 49, 98, ... of each episode) or, with ``windows``
(``dtwm_model.training.latent_windows``), windows at any start frame composed from a per-episode latent
cache; both go through ``InputBuilder.training_inputs``. ``TrainLevers`` (``train_levers``) pick
the AdamW / EMA implementations and the thread count (``benchmarks/train_throughput.py``).

Several processes (``accelerate launch --num_processes N``; gloo on CPU, NCCL on GPU): the model
is wrapped in DDP, so every backward averages the gradients over the processes; each process
draws its clips from its own disjoint share of the clip list (every N-th clip from its index)
and its K, timestep and noise from a stream seeded by (seed, process, step); ``batch_size`` is
per process, so one step sees N x batch_size clips. The learning-rate schedule counts optimizer
steps (it is kept out of ``accelerator.prepare``, whose scheduler wrapper would step it N
times per step). The logged loss is the mean over the processes; only the main process writes
the log and the checkpoint; a ``max_seconds`` stop is agreed by all processes.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from dtwm_data import keys
from dtwm_model.checkpoint import (
    TRAINING_DIR,
    TRAINING_LOG_FILE,
    load_training_state,
    read_trained_parameters,
    save_checkpoint,
)
from dtwm_model.network.inputs import ClipEncoder, InputBuilder, ModelInputs
from dtwm_model.network.loading import load_trainable_state_dict, trainable_parameter_groups, trainable_state_dict
from dtwm_model.network.parameterisation import predicted_x0
from dtwm_model.network.pipeline_config import DTWMConfig, TrainConfig

from .heldout import best_mode
from .train_levers import ADAMW_IMPLEMENTATIONS, THREAD_RECHECK_STEPS, TrainLevers

__all__ = [
    "sample_observed_k",
    "temporal_weights",
    "hand_heatmap",
    "loss_weights",
    "pixel_weights",
    "FlowMatchingObjective",
    "TrainingLog",
    "Trainer",
    "make_optimizer",
    "make_lr_scheduler",
    "rank_share",
]


# ------------------------------------------------------------------------------ weights
def sample_observed_k(rng: np.random.Generator, choices=keys.TRAIN_K_CHOICES) -> int:
    """K uniformly from ``choices`` ({4, 8, ..., 44})."""
    return int(choices[int(rng.integers(len(choices)))])


def temporal_weights(num_latents: int, observed_k: torch.Tensor, cfg: TrainConfig,
                     chunk: int = keys.CHUNK_LATENTS) -> torch.Tensor:
    """(B, T) loss weight per latent frame: observed / first predicted chunk / later."""
    t = torch.arange(num_latents, device=observed_k.device)[None]  # (1, T)
    m = (observed_k.long() // keys.TEMPORAL_GROUP)[:, None]  # (B, 1)
    w = torch.full((observed_k.shape[0], num_latents), cfg.weight_later, device=observed_k.device)
    w = torch.where(t <= m + chunk, torch.full_like(w, cfg.weight_first_chunk), w)
    return torch.where(t <= m, torch.full_like(w, cfg.weight_observed), w)


def hand_heatmap(centroids: torch.Tensor, valid: torch.Tensor, grid_hw: tuple[int, int],
                 sigma: float, cell_offset: float = 0.5) -> torch.Tensor:
    """(B, T, h, w) max over hands of unit-peak Gaussians at (y h, x w); invalid hands add 0.

    Cell (i, j) sits at (i + offset, j + offset) in grid units, the same convention as the
    tactile footprint (``TactileConfig.cell_offset``).
    """
    h, w = grid_hw
    dev = centroids.device
    ii = (torch.arange(h, device=dev, dtype=torch.float32) + cell_offset).view(1, 1, 1, h, 1)
    jj = (torch.arange(w, device=dev, dtype=torch.float32) + cell_offset).view(1, 1, 1, 1, w)
    cy = (centroids[..., 0].float() * h)[..., None, None]  # (B, T, 2, 1, 1)
    cx = (centroids[..., 1].float() * w)[..., None, None]
    g = torch.exp(-((ii - cy) ** 2 + (jj - cx) ** 2) / (2.0 * sigma**2))  # (B, T, 2, h, w)
    g = g * valid.float()[..., None, None]
    return g.amax(dim=2)


def loss_weights(inputs: ModelInputs, cfg: TrainConfig, chunk: int = keys.CHUNK_LATENTS,
                 cell_offset: float = 0.5) -> torch.Tensor:
    """(B, 1, T, h, w) = temporal weight x (1 + hand_weight H)."""
    if inputs.loss_centroids is None or inputs.loss_valid is None:
        raise ValueError("loss_weights: inputs carry no ground-truth hand locations (training inputs)")
    _, _, t, h, w = inputs.reference.shape
    temporal = temporal_weights(t, inputs.observed_k.to(inputs.reference.device), cfg, chunk)
    heat = hand_heatmap(inputs.loss_centroids, inputs.loss_valid, (h, w), cfg.hand_sigma, cell_offset)
    return (temporal[:, :, None, None] * (1.0 + cfg.hand_weight * heat))[:, None]


def pixel_weights(weight: torch.Tensor, block: int, group: int) -> torch.Tensor:
    """(B, 1, T, h, w) latent-cell weights -> (B, 1, F, H, W) on the pixels each cell decodes to
    (latent 0 = frame 0, latent t > 0 = frames 4(t-1)+1 .. 4t)."""
    frames = torch.cat([weight[:, :, :1], weight[:, :, 1:].repeat_interleave(group, dim=2)], dim=2)
    return frames.repeat_interleave(block, dim=3).repeat_interleave(block, dim=4)


# ---------------------------------------------------------------------------- objective
class FlowMatchingObjective:
    """Draws (sigma, t, noise), builds x_t and returns the weighted velocity loss."""

    def __init__(self, cfg: TrainConfig, chunk: int = keys.CHUNK_LATENTS, cell_offset: float = 0.5,
                 prediction: str = "velocity", codec=None):
        from diffusers import FlowMatchEulerDiscreteScheduler

        self.cfg, self.chunk, self.cell_offset, self.prediction = cfg, chunk, cell_offset, prediction
        if cfg.loss == "pixel_l1" and (prediction == "velocity" or not hasattr(codec, "decode_difference")):
            raise ValueError("TrainConfig.loss 'pixel_l1' needs x0 prediction and a linear codec "
                             "(PCABlockCodec.decode_difference)")
        self.codec = codec
        self.scheduler = FlowMatchEulerDiscreteScheduler(num_train_timesteps=cfg.num_train_timesteps,
                                                         shift=cfg.shift)
        self.sigmas = self.scheduler.sigmas[:-1].float() if len(self.scheduler.sigmas) > \
            cfg.num_train_timesteps else self.scheduler.sigmas.float()

    def sample_sigmas(self, batch: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """(sigma (B,), timestep (B,) = 1000 sigma): an index uniform over the training steps."""
        idx = torch.randint(0, len(self.sigmas), (batch,), generator=generator)
        sigma = self.sigmas[idx]
        if self.cfg.mean_sigma_share > 0:
            at_one = torch.rand(batch, generator=generator) < self.cfg.mean_sigma_share
            sigma = torch.where(at_one, torch.ones_like(sigma), sigma)
        return sigma, sigma * self.cfg.num_train_timesteps

    def __call__(self, model, inputs: ModelInputs, text: torch.Tensor, generator: torch.Generator
                 ) -> tuple[torch.Tensor, dict]:
        x0 = inputs.latents
        b = x0.shape[0]
        sigma, timestep = self.sample_sigmas(b, generator)
        noise = torch.randn(x0.shape, generator=generator).to(x0.device, x0.dtype)
        s = sigma.to(x0.device, x0.dtype).view(b, 1, 1, 1, 1)
        noisy = (1.0 - s) * x0 + s * noise
        out = model(inputs.model_input(noisy), timestep.to(x0.device), text, inputs.observed_k,
                    tactile=inputs.tactile)
        if self.prediction == "velocity":
            pred, target = out.float(), (noise - x0).float()
        else:  # the clean latents themselves: the loss is the latent (~pixel) error of x0
            pred = predicted_x0(self.prediction, out.float(), noisy.float(), s.float(), inputs.reference.float())
            target = x0.float()
        weight = loss_weights(inputs, self.cfg, self.chunk, self.cell_offset).to(pred.device)
        if self.cfg.loss == "pixel_l1":
            err = self.codec.decode_difference(pred - target).abs()  # (B, 3, F, H, W)
            weight = pixel_weights(weight, self.codec.spatial_factor, self.codec.temporal_factor)
        else:
            err = (pred - target) ** 2
        loss = (err * weight).sum() / (weight.sum() * err.shape[1]).clamp_min(1e-8)
        return loss, {"sigma": sigma.mean().item(), "k": inputs.observed_k.float().mean().item()}


# --------------------------------------------------------------------------- optimiser
def make_optimizer(groups: dict[str, list[torch.nn.Parameter]], cfg: TrainConfig,
                   cpu_offload: bool = False, implementation: str = "default") -> torch.optim.Optimizer:
    """One AdamW over every trainable group (one param group per name, same settings).

    ``cpu_offload`` (DeepSpeed ZeRO-Offload): DeepSpeed's CPU AdamW, the same update rule,
    because ZeRO-Offload steps the optimizer on the host. ``implementation`` (``TrainLevers.adamw``):
    torch's 'default' (a per-parameter loop on CPU), 'foreach' (multi-tensor) or 'fused'.
    """
    param_groups = [{"params": ps, "name": name} for name, ps in groups.items() if ps]
    kwargs = dict(lr=cfg.learning_rate, betas=tuple(cfg.betas), eps=cfg.eps, weight_decay=cfg.weight_decay)
    if cpu_offload:
        from deepspeed.ops.adam import DeepSpeedCPUAdam

        return DeepSpeedCPUAdam(param_groups, adamw_mode=True, **kwargs)
    if implementation not in ADAMW_IMPLEMENTATIONS:
        raise ValueError(f"AdamW implementation {implementation!r}: one of {ADAMW_IMPLEMENTATIONS}")
    if implementation != "default":
        kwargs[implementation] = True
    return torch.optim.AdamW(param_groups, **kwargs)


def _deepspeed_offload(accelerator) -> tuple[bool, bool]:
    """(running under DeepSpeed, optimizer offloaded to the CPU)."""
    plugin = getattr(accelerator.state, "deepspeed_plugin", None)
    if plugin is None:
        return False, False
    zero = plugin.deepspeed_config.get("zero_optimization", {})
    return True, zero.get("offload_optimizer", {}).get("device", "none") == "cpu"



def _warn_if_deepspeed_dropped(running: bool) -> None:
    """Say so when the launcher asked for DeepSpeed (``ACCELERATE_USE_DEEPSPEED``) and this
    accelerator runs without it: on a machine without CUDA, ``Accelerator(cpu=True)`` leaves
    DeepSpeed out and trains with plain DDP."""
    import os
    import warnings

    if not running and os.environ.get("ACCELERATE_USE_DEEPSPEED", "false").lower() == "true":
        warnings.warn("the launcher asked for DeepSpeed, but this accelerator runs without it (no CUDA: "
                      "Accelerator(cpu=True)); training goes on without ZeRO", stacklevel=3)


def make_lr_scheduler(optimizer: torch.optim.Optimizer, cfg: TrainConfig):
    """Linear warmup over ``warmup_steps`` optimizer steps, then constant."""
    warm = max(cfg.warmup_steps, 0)
    return torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda step: 1.0 if warm == 0 else min(1.0, (step + 1) / warm))


LIVE_WEIGHTS = "live_weights.safetensors"
LAST_CHECKPOINT = "checkpoints/last"
"""Where ``Trainer.train(checkpoint_every_s=...)`` keeps its latest resumable checkpoint."""


def rank_share(clip_ids: list[str], index: int, count: int) -> list[str]:
    """The clips process ``index`` of ``count`` draws from: every count-th from ``index``
    (disjoint shares); all clips, with a warning, when there are fewer clips than processes."""
    if count <= 1:
        return list(clip_ids)
    if len(clip_ids) < count:
        import warnings

        warnings.warn(f"{len(clip_ids)} training clips for {count} processes: every process "
                      f"draws from all of them", stacklevel=2)
        return list(clip_ids)
    return list(clip_ids[index::count])


# ---------------------------------------------------------------------------------- log
class TrainingLog:
    """Appends one JSON object per logged step (step, loss, lr, seconds, ...) to a JSONL file."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def write(self, **record) -> None:
        with self.path.open("a") as f:
            f.write(json.dumps(record) + "\n")

    def truncate_after(self, step: int) -> None:
        """Drop lines past ``step`` (a resumed run rewrites them)."""
        if not self.path.is_file():
            return
        lines = [ln for ln in self.path.read_text().splitlines() if ln.strip()]
        kept = [ln for ln in lines if json.loads(ln).get("step", 0) <= step]
        self.path.write_text("".join(ln + "\n" for ln in kept))

    def read(self) -> list[dict]:
        if not self.path.is_file():
            return []
        return [json.loads(ln) for ln in self.path.read_text().splitlines() if ln.strip()]


# ------------------------------------------------------------------------------ trainer
@dataclass
class TrainerState:
    step: int = 0
    seconds: float = 0.0
    losses: list[float] = field(default_factory=list)


class Trainer:
    """The accelerate training loop over a clip cache (see ``commands/train.py`` for the CLI).

    Built from the pieces so tests can hand in a tiny model, codec and text encoder:
    ``model`` (DTWMTransformer with trainable parameters set up by ``apply_lora``),
    ``builder`` (InputBuilder), ``text`` (PromptEncoder), ``store`` (ClipStore) and the ids.
    ``windows`` (``dtwm_model.training.latent_windows.LatentWindows``): draw sliding windows at any start
    frame of the training episodes instead of the clips themselves. ``levers``
    (``TrainLevers``): CPU speed settings that leave the update rule unchanged.
    """

    def __init__(self, cfg: DTWMConfig, model, builder: InputBuilder, text, store, clip_ids: list[str],
                 out_dir: str | Path, accelerator=None, cache_dir: str | Path | None = None, stats=None,
                 heldout=None, windows=None, levers: "TrainLevers | None" = None):
        from accelerate import Accelerator


        if not clip_ids:
            raise ValueError("Trainer: no training clips")
        self.cfg, self.tc = cfg, cfg.train
        self.builder, self.text, self.store, self.clip_ids = builder, text, store, list(clip_ids)
        self.out_dir, self.stats = Path(out_dir), stats
        self.levers = levers or TrainLevers()
        self.levers.apply_threads()
        cuda = torch.cuda.is_available()
        self.accelerator = accelerator or Accelerator(
            mixed_precision=self.tc.mixed_precision if cuda else "no", cpu=not cuda)
        if cuda and self.tc.gradient_checkpointing:
            model.transformer.enable_gradient_checkpointing()
        self.groups = trainable_parameter_groups(model)
        self.raw_model = model
        self.deepspeed, offload = _deepspeed_offload(self.accelerator)
        _warn_if_deepspeed_dropped(self.deepspeed)
        optimizer = make_optimizer(self.groups, self.tc, cpu_offload=offload,
                                   implementation=self.levers.adamw)
        self.model, self.optimizer = self.accelerator.prepare(model, optimizer)
        # on the prepared optimizer (under DeepSpeed: its wrapper's param groups), stepped once
        # per optimizer step whatever the number of processes
        self.lr_scheduler = make_lr_scheduler(self.optimizer, self.tc)
        if self.deepspeed:
            self.accelerator.register_for_checkpointing(self.lr_scheduler)
        self.rank_clip_ids = rank_share(self.clip_ids, self.accelerator.process_index,
                                        self.accelerator.num_processes)
        self.windows = None if windows is None else \
            windows.share(self.accelerator.process_index, self.accelerator.num_processes)
        self.last_batch_ids: list[str] = []
        self.objective = FlowMatchingObjective(self.tc, cfg.model.chunk_latents, cfg.model.tactile.cell_offset,
                                               cfg.model.prediction, codec=builder.codec)
        self.encoder = ClipEncoder(builder, cache_dir, enabled=self.tc.cache_latents)
        self.ema = None
        if self.tc.ema_decay > 0:
            from diffusers.training_utils import EMAModel

            self.ema = EMAModel(self._trained(), decay=self.tc.ema_decay, foreach=self.levers.foreach_ema)
        self.heldout = heldout  # a HeldOutCheck (dtwm_model.training.heldout) or None
        self.last_check: dict | None = None
        self.state = TrainerState()
        self.log = TrainingLog(self.out_dir / TRAINING_LOG_FILE)
        self._seed_streams(0)

    # ------------------------------------------------------------------------ randomness
    def _seed_streams(self, step: int) -> None:
        """Data (clip ids, K) and noise streams, derived from (seed, process, step) so a resumed
        run continues with fresh, reproducible draws."""
        seed = [self.tc.seed, self.accelerator.process_index, step]
        self.rng = np.random.default_rng(seed)
        self.generator = torch.Generator().manual_seed(int(np.random.default_rng(seed + [1]).integers(2**62)))

    # ----------------------------------------------------------------------------- data
    def encoding(self, clip_id: str):
        return self.encoder.get(clip_id, lambda: self.store.load(clip_id))

    def next_batch(self) -> ModelInputs:
        """``batch_size`` clips (or sliding windows) drawn from this process's share, each with its K."""
        if self.windows is not None:
            picks = [self.windows.draw(self.rng) for _ in range(self.tc.batch_size)]
            ids = [self.windows.label(*p) for p in picks]
            encodings = [self.windows.window(*p) for p in picks]
        else:
            share = self.rank_clip_ids
            ids = [share[int(i)] for i in self.rng.integers(len(share), size=self.tc.batch_size)]
            encodings = [self.encoding(c) for c in ids]
        self.last_batch_ids = ids
        items = [self.builder.training_inputs(e, sample_observed_k(self.rng, self.tc.k_choices))
                 for e in encodings]
        batch = ModelInputs.cat(items)
        drop = self.rng.random(len(ids)) < self.tc.negative_prompt_prob
        batch.prompts = [self.cfg.sampler.negative_prompt if d else p for d, p in zip(drop, batch.prompts)]
        return batch.to(self.accelerator.device)

    def pre_encode(self, progress: bool = True) -> None:
        """Encode every prompt once, then (cacheable codecs only) every clip, with tqdm, so step
        timings measure training. umt5-xxl is released after the prompts are cached."""
        from tqdm.auto import tqdm

        prompts = sorted({self._prompt_of(c) for c in self.clip_ids} | {self.cfg.sampler.negative_prompt})
        self.text(prompts)
        if self.cfg.text.kind != "tiny" and hasattr(self.text, "release"):
            self.text.release()
        if self.windows is not None:
            held = self.windows.build(progress=progress and self.accelerator.is_local_main_process)
            if progress and self.accelerator.is_local_main_process:
                print(f"sliding windows: {len(self.windows)} windows of {len(self.windows.segments)} episode "
                      f"segments, latent cache {held / 2**20:.0f} MiB")
            return
        if not (self.builder.composable and self.tc.cache_latents):
            return
        for c in tqdm(self.rank_clip_ids, desc="encode clips", disable=not progress or
                      not self.accelerator.is_local_main_process):
            self.encoding(c)

    def _prompt_of(self, clip_id: str) -> str:
        meta = getattr(self.store, "meta", None)
        if meta is not None:
            m = meta(clip_id)
            return m.get("instruction") or keys.instruction_for_task(m.get("task", ""))
        return self.encoding(clip_id).prompt

    # ----------------------------------------------------------------------------- step
    def train_step(self) -> tuple[float, float]:
        """One optimizer step; returns (loss averaged over the processes, grad norm)."""
        loss = self.compute_gradients()
        norm = self.apply_update()
        if self.accelerator.num_processes > 1:
            loss = self.accelerator.reduce(loss, "mean")
        return float(loss), norm

    def compute_gradients(self) -> torch.Tensor:
        """Draw a batch, run the loss and its backward (all-reduced across processes unless
        inside ``accelerator.no_sync``); returns the detached local loss."""
        self.model.train()
        batch = self.next_batch()
        text = self.text(batch.prompts).to(self.accelerator.device)
        with self.accelerator.autocast():
            loss, _ = self.objective(self.model, batch, text, self.generator)
        self.accelerator.backward(loss)
        return loss.detach()

    def apply_update(self) -> float:
        """Clip, step the optimizer, the schedule and the EMA; returns the gradient norm."""
        norm = self.accelerator.clip_grad_norm_(
            [p for ps in self.groups.values() for p in ps], self.tc.max_grad_norm)
        self.last_lr = self.lr_scheduler.get_last_lr()[0]  # the rate this step uses
        self.optimizer.step()
        self.lr_scheduler.step()
        self.optimizer.zero_grad(set_to_none=True)
        if self.ema is not None:
            self.ema.step(self._trained())
        return float(norm) if norm is not None else float("nan")

    def _out_of_time(self, stop_at: float | None) -> bool:
        """Whether the ``max_seconds`` budget is spent, agreed across processes (one process
        stopping alone would leave the others waiting in the next all-reduce)."""
        if stop_at is None:
            return False
        late = torch.tensor(float(time.monotonic() >= stop_at), device=self.accelerator.device)
        if self.accelerator.num_processes > 1:
            late = self.accelerator.reduce(late, "max")
        return bool(late.item() > 0)

    def train(self, max_steps: int | None = None, progress: bool = True,
              max_seconds: float | None = None, checkpoint_every_s: float | None = None) -> TrainerState:
        """Run until ``max_steps`` (default ``TrainConfig.max_steps``), logging and saving.

        ``max_seconds``: also stop once this much wall time has passed (a CPU shared with other
        work slows steps unpredictably); the last step then runs the held-out check and saves
        as a planned last step would. ``checkpoint_every_s``: also save a resumable checkpoint
        to ``<out>/checkpoints/last`` whenever this much wall time passed since the last one (a
        long run survives being killed; ``resume`` it)."""
        from tqdm.auto import tqdm

        total = max_steps or self.tc.max_steps
        main = self.accelerator.is_main_process
        bar = tqdm(total=total, initial=self.state.step, desc="train", disable=not progress or not main)
        stop_at = None if max_seconds is None else time.monotonic() + max_seconds
        next_save = None if not checkpoint_every_s else time.monotonic() + checkpoint_every_s
        while self.state.step < total:
            t0 = time.perf_counter()
            if self.state.step % THREAD_RECHECK_STEPS == 0:
                self.levers.apply_threads()  # the machine's load changes over a long run
            loss, norm = self.train_step()
            self.state.step += 1
            if self.state.step < total and self._out_of_time(stop_at):
                total = self.state.step  # out of time: this step is the last
                if main:
                    self.log.write(step=total, stopped="max_seconds", max_seconds=max_seconds)
            self.state.seconds += time.perf_counter() - t0
            self.state.losses.append(loss)
            step = self.state.step
            if main and (step % self.tc.log_every == 0 or step in (1, total)):
                recent = self.state.losses[-self.tc.log_every:]
                self.log.write(step=step, loss=float(np.mean(recent)), last_loss=loss, grad_norm=norm,
                               lr=self.last_lr, seconds=round(self.state.seconds, 3))
            if main and self.heldout is not None and self.tc.eval_every and \
                    (step % self.tc.eval_every == 0 or step == total):
                self.last_check = self.check_heldout()
                self.log.write(step=step, heldout=self.last_check, seconds=round(self.state.seconds, 3))
            bar.update(1)
            bar.set_postfix(loss=f"{loss:.4f}")
            if step % self.tc.save_every == 0 and step < total:
                self.save(self.out_dir / "checkpoints" / f"step-{step:06d}")
            if next_save is not None and step < total and self._out_of_time(next_save):  # agreed
                self.save(self.out_dir / LAST_CHECKPOINT)
                next_save = time.monotonic() + checkpoint_every_s
        bar.close()
        if self.last_check is not None:
            self.choose_sampler_mode(self.last_check)
        self.save(self.out_dir)
        return self.state

    def choose_sampler_mode(self, check: dict) -> str:
        """Store the sampler mode that scored better on the held-out check in the config the
        checkpoint carries (the node and ``dtwm predict`` read their defaults from it)."""
        import dataclasses


        mode = best_mode(check)
        self.cfg.sampler = dataclasses.replace(self.cfg.sampler, num_inference_steps=check[mode]["steps"])
        self.log.write(step=self.state.step, sampler_mode=mode, num_inference_steps=check[mode]["steps"])
        return mode

    # ------------------------------------------------------------------------- EMA / check
    def _trained(self) -> list[torch.nn.Parameter]:
        return [p for ps in self.groups.values() for p in ps]

    def averaged(self):
        """Context manager: the EMA weights in the model (checks, saving), then the live ones."""
        import contextlib

        @contextlib.contextmanager
        def swap():
            if self.ema is None:
                yield
                return
            params = self._trained()
            self.ema.store(params)
            self.ema.copy_to(params)
            try:
                yield
            finally:
                self.ema.restore(params)

        return swap()

    def check_heldout(self) -> dict:
        """The held-out check (``dtwm_model.training.heldout``) on the weights a checkpoint would hold."""
        with self.averaged():
            return self.heldout(self.cfg, self.raw_model, self.builder.codec, self.text, self.stats)

    # ----------------------------------------------------------------------- checkpoints
    def save(self, path: str | Path, training_state: bool = True) -> Path:
        """Write a checkpoint (with the EMA weights when the recipe keeps an average; the live
        weights then go to ``training_state/live_weights.safetensors`` for resuming)."""
        path = Path(path)
        with self.averaged():
            self._save(path, training_state)
        if self.ema is not None and training_state and self.accelerator.is_main_process:
            from safetensors.torch import save_file


            (path / TRAINING_DIR).mkdir(parents=True, exist_ok=True)
            save_file(trainable_state_dict(self.accelerator.unwrap_model(self.model)),
                      str(path / TRAINING_DIR / LIVE_WEIGHTS))
        return path

    def _save(self, path: Path, training_state: bool) -> Path:
        """Write a checkpoint. Under DeepSpeed the partitioned optimizer state is written by
        every rank through ``accelerator.save_state`` into ``training_state/accelerate``."""
        path = Path(path)
        self.accelerator.wait_for_everyone()
        if self.deepspeed and training_state:
            self.accelerator.save_state(str(path / TRAINING_DIR / "accelerate"))
        if self.accelerator.is_main_process:
            own_state = training_state and not self.deepspeed
            save_checkpoint(
                path, self.accelerator.unwrap_model(self.model), self.cfg, stats=self.stats,
                codec=self.builder.codec, text=self.text,
                optimizer=self.optimizer if own_state else None,
                lr_scheduler=self.lr_scheduler if own_state else None,
                step=self.state.step, seconds=self.state.seconds, keep_training_dir=self.deepspeed,
            )
        self.accelerator.wait_for_everyone()
        return path

    def resume(self, path: str | Path) -> int:
        """Load trained parameters, optimizer/scheduler state and the step from a checkpoint."""
        model = self.accelerator.unwrap_model(self.model)
        load_trainable_state_dict(model, read_trained_parameters(path), source=str(path))
        live = Path(path) / TRAINING_DIR / LIVE_WEIGHTS
        if self.ema is not None:
            from safetensors.torch import load_file

            self.ema = type(self.ema)(self._trained(), decay=self.tc.ema_decay,  # average = saved
                                      foreach=self.levers.foreach_ema)
            if live.is_file():
                load_trainable_state_dict(model, load_file(str(live)), source=str(live))
        if self.deepspeed:
            self.accelerator.load_state(str(Path(path) / TRAINING_DIR / "accelerate"))
            info = load_training_state(path)
        else:
            info = load_training_state(path, self.optimizer, self.lr_scheduler)
        self.state.step, self.state.seconds = int(info["step"]), float(info.get("seconds", 0.0))
        if self.ema is not None:
            self.ema.optimization_step = self.state.step  # the decay's warm-up is behind us
        if self.accelerator.is_main_process:
            self.log.truncate_after(self.state.step)
        self.accelerator.wait_for_everyone()
        self._seed_streams(self.state.step)
        return self.state.step

"""The DTWM sampling loop, separate from the model and the scheduler (diffusers style).

Deployment setting of the full preset (appendix "Evaluation protocol"): flow-matching Euler
(``FlowMatchEulerDiscreteScheduler``, shift 12), 30 steps, classifier-free guidance 6.0 against
the negative prompt "bad detailed", observed latents held at their clean encodings with
timestep 0 throughout, all predicted latents (36 pixel frames at K = 12) denoised in one pass.

Two savings are designed in:

* **observed-block K/V cache** -- the observed block attends only to itself and is clean at
  timestep 0, so its keys and values are the same at every step. ``encode_observed`` computes
  them once per prompt branch; each step then runs only the predicted tokens against them
  (``DTWMTransformer`` docstring). The cached call returns zeros for the observed frames, so the
  Euler step leaves them exactly clean. A one-step prediction runs one full forward instead
  (nothing would reuse the cache).
* **batched guidance** -- the conditional and the negative-prompt branch run as one batch of 2B.

The model's output becomes a velocity in ``parameterisation`` (v-prediction as in the paper, or
x0 anchored on frame K for the tiny preset). One step from sigma 1 (``num_inference_steps=1``)
lands exactly on the model's x0 estimate, the conditional-mean prediction; more steps sample.

``use_kv_cache=False, batch_guidance=False`` is the naive reference (full forward per branch per
step); ``benchmarks/sampler.py`` times both and checks they agree.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import torch

from dtwm_model.inference.cancel import SamplingCancelled
from dtwm_model.network.inputs import ModelInputs
from dtwm_model.network.parameterisation import velocity
from dtwm_model.network.pipeline_config import SamplerConfig

__all__ = ["DTWMSampler", "SamplerOutput", "make_scheduler"]


def make_scheduler(shift: float, num_train_timesteps: int = 1000):
    from dtwm_model.network.library_imports import FlowMatchEulerDiscreteScheduler

    return FlowMatchEulerDiscreteScheduler(num_train_timesteps=num_train_timesteps, shift=shift)


@dataclass
class SamplerOutput:
    latents: torch.Tensor
    """(B, z, T, h, w) denoised latents (observed frames = their clean encodings)."""
    timings: dict[str, float] = field(default_factory=dict)
    """Seconds: 'cache' (tactile state and observed block), 'denoise' (all steps), 'step_<i>'
    (each step, 1-based), 'model_calls' (count)."""


def _duplicate(inputs: ModelInputs) -> ModelInputs:
    """The batch twice (conditional branch, then negative branch)."""
    return ModelInputs.cat([inputs, inputs])


class DTWMSampler:
    """``sampler(model, inputs, prompt_embeds, negative_embeds) -> SamplerOutput``."""

    def __init__(self, cfg: SamplerConfig | None = None, num_train_timesteps: int = 1000):
        self.cfg = cfg or SamplerConfig()
        self.num_train_timesteps = num_train_timesteps

    def initial_noise(self, shape, generator: torch.Generator | None, device, dtype) -> torch.Tensor:
        """Gaussian noise drawn on the CPU (same draws on every device) then moved."""
        return torch.randn(shape, generator=generator, dtype=torch.float32).to(device=device, dtype=dtype)

    def _guided(self) -> bool:
        return self.cfg.guidance_scale != 1.0

    def _branches(self, inputs: ModelInputs, pos: torch.Tensor, neg: torch.Tensor | None):
        """[(inputs, text)] per model call: one batched call, or one per branch."""
        if not self._guided() or neg is None:
            return [(inputs, pos)]
        if self.cfg.batch_guidance:
            return [(_duplicate(inputs), torch.cat([pos, neg]))]
        return [(inputs, pos), (inputs, neg)]

    @staticmethod
    def _k(inputs: ModelInputs):
        k = inputs.observed_k
        return int(k[0]) if bool((k == k[0]).all()) else k

    def _velocity(self, model, calls, caches, states, x: torch.Tensor, t: torch.Tensor,
                  anchor: torch.Tensor) -> torch.Tensor:
        outs = []
        for (inp, text), cache, state in zip(calls, caches, states):
            reps = inp.batch_size // x.shape[0]
            xin = inp.model_input(x.repeat(reps, 1, 1, 1, 1))
            tt = t.expand(inp.batch_size).to(x.device)
            outs.append(model(xin, tt, text, self._k(inp), tactile=state, observed_cache=cache))
        out = torch.cat(outs) if len(outs) > 1 else outs[0]
        if len(out) != x.shape[0]:
            # guidance on the raw output: x0 and v are affine in it, so this is guidance on v
            cond, uncond = out.float().chunk(2)
            out = uncond + self.cfg.guidance_scale * (cond - uncond)
        sigma = t.float() / self.num_train_timesteps
        return velocity(model.cfg.prediction, out.float(), x.float(), sigma, anchor)

    @torch.no_grad()
    def __call__(self, model, inputs: ModelInputs, prompt_embeds: torch.Tensor,
                 negative_embeds: torch.Tensor | None = None, generator: torch.Generator | None = None,
                 cancel=None) -> SamplerOutput:
        """Denoise the predicted latents of ``inputs`` (latents (B, z, T, h, w) on the model's
        device); ``prompt_embeds`` / ``negative_embeds`` (B, L, D). ``cancel``: an object with
        ``is_set()`` (a ``threading.Event``) checked before every step; when set,
        :class:`SamplingCancelled` is raised (a node shutting down mid-prediction)."""
        dtype = next(model.parameters()).dtype
        device = inputs.reference.device
        if generator is None and self.cfg.seed is not None:
            generator = torch.Generator().manual_seed(self.cfg.seed)
        scheduler = make_scheduler(self.cfg.shift, self.num_train_timesteps)
        scheduler.set_timesteps(self.cfg.num_inference_steps, device=device)
        clean, keep = inputs.reference.float().to(device), inputs.observed_mask().to(device)
        inputs = inputs.to(device=device, dtype=dtype)
        calls = self._branches(inputs, prompt_embeds.to(device, dtype),
                               None if negative_embeds is None else negative_embeds.to(device, dtype))
        x = self.initial_noise(inputs.reference.shape, generator, device, torch.float32)
        x = torch.where(keep, clean, x)
        timings = {"model_calls": 0}
        t0 = time.perf_counter()
        # The tactile state depends on the inputs and K, never on the noisy latents or the
        # step: prepared once per branch for the whole prediction.
        states = [model.prepare_tactile(inp.tactile, inp.reference, self._k(inp)) for inp, _ in calls]
        caches = [None] * len(calls)
        # The cache pays only when a later step reuses it: with one step, the cached call plus the
        # cache's own pass cost more than one full forward (measured 653 vs 483 ms, tiny model).
        if self.cfg.use_kv_cache and len(scheduler.timesteps) > 1:
            caches = [model.encode_observed(
                inp.model_input(x.to(dtype).repeat(inp.batch_size // x.shape[0], 1, 1, 1, 1)),
                text, self._k(inp), state) for (inp, text), state in zip(calls, states)]
        timings["cache"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        for i, t in enumerate(scheduler.timesteps, start=1):
            if cancel is not None and cancel.is_set():
                raise SamplingCancelled("sampling cancelled")
            ts = time.perf_counter()
            v = self._velocity(model, calls, caches, states, x.to(dtype), t, clean)
            timings["model_calls"] += len(calls)
            x = scheduler.step(v, t, x, return_dict=False)[0]
            x = torch.where(keep, clean, x)  # observed latents stay exactly clean
            if x.device.type == "cuda":  # kernels run asynchronously: time the step, not its launch
                torch.cuda.synchronize(x.device)
            timings[f"step_{i}"] = time.perf_counter() - ts
        timings["denoise"] = time.perf_counter() - t1
        return SamplerOutput(latents=x, timings=timings)

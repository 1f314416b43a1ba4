"""What the transformer's output means: the one place that turns it into x0 and a velocity.

Flow matching (``training`` and ``sampler``) uses x_t = (1 - s) x0 + s eps and the Euler
velocity v = eps - x0 = (x_t - x0) / s. Two output parameterisations (``ModelConfig.prediction``):

* ``velocity`` -- the paper's (Wan2.2): the output is v itself, x0 = x_t - s v.
* ``x0_anchored`` -- the output is the change of the clean latents from the anchor, the
  reference latents of the inputs (frames 0..K encoded, every later frame encoding frame K
  repeated): x0 = anchor + output. The output layer starts at zero, so an untrained model
  predicts "hold frame K" at every noise level and after any number of steps (one Euler step
  from s = 1 lands exactly on its x0). With v-prediction the network must instead reproduce its
  input noise to express "no change", and every error of that identity map lands in x0 (model
  audit, section D).
"""

from __future__ import annotations

import torch

from .config import PREDICTIONS

__all__ = ["PREDICTIONS", "predicted_x0", "velocity", "zero_output_layer"]


def _sigma(sigma: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    s = torch.as_tensor(sigma, device=like.device, dtype=like.dtype)
    return s.reshape(-1, *([1] * (like.ndim - 1))) if s.ndim else s


def predicted_x0(prediction: str, output: torch.Tensor, x_t: torch.Tensor, sigma,
                 anchor: torch.Tensor | None) -> torch.Tensor:
    """Clean-latent estimate of a model output (B, z, T, h, w); ``sigma`` scalar or (B,)."""
    if prediction == "velocity":
        return x_t - _sigma(sigma, output) * output
    if prediction == "x0_anchored":
        if anchor is None:
            raise ValueError("x0_anchored prediction needs the anchor (reference) latents")
        return anchor.to(output.dtype) + output
    raise ValueError(f"unknown prediction {prediction!r}; choose from {PREDICTIONS}")


def velocity(prediction: str, output: torch.Tensor, x_t: torch.Tensor, sigma,
             anchor: torch.Tensor | None) -> torch.Tensor:
    """The Euler velocity (x_t - x0) / s of a model output; ``sigma`` must be > 0."""
    if prediction == "velocity":
        return output
    x0 = predicted_x0(prediction, output, x_t, sigma, anchor)
    return (x_t - x0) / _sigma(sigma, output)


@torch.no_grad()
def zero_output_layer(transformer) -> None:
    """Zero ``proj_out`` of a diffusers Wan transformer (x0_anchored models start at "hold")."""
    transformer.proj_out.weight.zero_()
    if transformer.proj_out.bias is not None:
        transformer.proj_out.bias.zero_()

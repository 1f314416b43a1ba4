"""How a prediction is cancelled between denoising steps, without torch: the node's process
(which imports no torch when the model runs in a process of its own) catches it."""

from __future__ import annotations

__all__ = ["SamplingCancelled"]


class SamplingCancelled(RuntimeError):
    """The sampler's ``cancel`` flag was set between two denoising steps."""

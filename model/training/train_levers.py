"""Speed settings of the training loop on CPU (``TrainLevers``): the AdamW and EMA implementations
and the intra-op thread count. None changes what a step computes beyond float rounding;
``benchmarks/train_throughput.py`` measures each against the default loop.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch

__all__ = ["ADAMW_IMPLEMENTATIONS", "OTHER_LOAD_MARGIN", "THREAD_RECHECK_STEPS", "TrainLevers"]

ADAMW_IMPLEMENTATIONS = ("default", "foreach", "fused")
THREAD_RECHECK_STEPS = 25
OTHER_LOAD_MARGIN = 0.5
"""Load from other work, in cores, beyond what the cores torch leaves free absorb, before
``busy_threads`` applies: half a core, over the load average's background noise."""
_TORCH_THREADS = torch.get_num_threads()  # torch's own choice, before any lever changed it


@dataclass
class TrainLevers:
    """CPU throughput settings of the loop; none changes what a step computes beyond float
    rounding (``benchmarks/train_throughput.py`` measures each)."""

    adamw: str = "default"
    """AdamW implementation: 'default', 'foreach' or 'fused' (``make_optimizer``)."""
    foreach_ema: bool = False
    """Step the EMA with multi-tensor ops (diffusers ``EMAModel(foreach=True)``)."""
    threads: int | None = None
    """``torch.set_num_threads`` (None: torch's choice, one per core, unless ``busy_threads``)."""
    busy_threads: int | None = None
    """Intra-op threads while other work holds the cores (:meth:`other_load` over
    ``cpus - torch's threads + OTHER_LOAD_MARGIN``), rechecked every ``THREAD_RECHECK_STEPS``
    steps: torch's OpenMP threads spin-wait for each other, so on cores other processes already
    fill two threads lose to one (``benchmarks/train_throughput.py``). None: never switch."""
    interop_threads: int | None = None
    """``torch.set_num_interop_threads`` (None: leave it; settable once per process)."""

    def __post_init__(self):
        if self.adamw not in ADAMW_IMPLEMENTATIONS:
            raise ValueError(f"TrainLevers.adamw: {self.adamw!r} must be one of {ADAMW_IMPLEMENTATIONS}")
        for name in ("threads", "interop_threads", "busy_threads"):
            v = getattr(self, name)
            if v is not None and v < 1:
                raise ValueError(f"TrainLevers.{name}: {v} must be >= 1 or None")

    @classmethod
    def fast(cls) -> "TrainLevers":
        """The settings the throughput benchmark found faster on 2 CPU cores."""
        return cls(adamw="foreach", foreach_ema=True, busy_threads=1)

    def chosen_threads(self) -> int:
        """The intra-op thread count these settings pick now."""
        if self.threads is not None:
            return self.threads
        cpus = os.cpu_count() or 1
        if self.busy_threads is not None and self.other_load() > cpus - _TORCH_THREADS + OTHER_LOAD_MARGIN:
            return self.busy_threads
        return _TORCH_THREADS

    @staticmethod
    def other_load() -> float:
        """The 1-minute load average less this process's intra-op threads, which count in it
        while steps run: what other work puts on the cores. Comparing the whole load average
        with the CPU count would count the trainer's own threads, so on two free cores it would
        always switch to one thread, at about 0.6x the samples/s of two
        (``benchmarks/train_throughput.py``)."""
        return os.getloadavg()[0] - torch.get_num_threads()

    def apply_threads(self) -> None:
        if self.threads is not None or self.busy_threads is not None:
            torch.set_num_threads(self.chosen_threads())
        if self.interop_threads is not None and torch.get_num_interop_threads() != self.interop_threads:
            try:
                torch.set_num_interop_threads(self.interop_threads)
            except RuntimeError:  # parallel work already ran in this process: keep the current
                pass

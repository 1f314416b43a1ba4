"""Stand-in predictors loaded in a model process by ``test_model_process.py`` (no torch)."""

from __future__ import annotations

import os
import sys
import time
import weakref
from types import SimpleNamespace

import numpy as np

SEEN: list = []
"""A weak reference to each window's frames ``StandIn.predict`` was given (in-process use)."""


class StandIn:
    """Predicts frame K repeated, tagged with its seed and settings; ``predict(hold=s)`` takes
    ``s`` seconds, checking ``cancel`` every 10 ms as the sampler checks it between steps."""

    takes_seed = True
    context_frames = 2
    publish_hw = (6, 8)

    def __init__(self):
        self.settings = {}
        self.text = SimpleNamespace(disk_error="prompt cache: /nowhere is read-only")

    def configure(self, **settings):
        if settings.get("steps", 1) < 1:
            raise ValueError("steps must be at least 1")
        self.settings.update(settings)
        return self

    def predict(self, window, *, seed: int, cancel=None, hold: float = 0.0, out_hw=None,
                hang_up: bool = False):
        from dtwm_model.inference.cancel import SamplingCancelled

        SEEN.append(weakref.ref(window.frames))
        if hang_up:  # the socket to the node fails while this process lives on
            os.close(int(sys.argv[sys.argv.index("--fd") + 1]))
            time.sleep(60)

        end = time.monotonic() + hold
        while time.monotonic() < end:
            if cancel is not None and cancel.is_set():
                raise SamplingCancelled("sampling cancelled")
            time.sleep(0.01)
        self.text.disk_error = "prompt cache: /nowhere is full"  # as an encode might find it
        frames = np.repeat(np.asarray(window.frames)[-1:], 3, axis=0)
        return SimpleNamespace(frames=frames, timings={"total": 0.0, "seed": float(seed),
                                                       **{k: float(v) for k, v in self.settings.items()}},
                               world_model="held")


class CheckpointProblem(Exception):
    """An exception class outside the standard library."""


def make(fail: str = "", sleep: float = 0.0) -> StandIn:
    time.sleep(sleep)
    if fail == "missing":
        raise FileNotFoundError("/ckpt/model.safetensors: no such file (put the weights there)")
    if fail == "custom":
        raise CheckpointProblem("/ckpt/config.json: field 'model' is missing")
    return StandIn()


def environment(name: str):
    """A loader that reports the model process's own ``os.environ[name]`` as its load error
    (``/proc/<pid>/environ`` is not that: glibc's dynamic loader truncates ``GLIBC_TUNABLES``
    there at its first tunable)."""
    raise LookupError(f"{name}={os.environ.get(name)}")

"""What the model's processes leave unimported: the switch, and the packages the model process hides.

Two things cost a process that loads the model memory and start-up time for nothing:

- torch's compiler, which diffusers and transformers touch at import time: deferred by
  :mod:`dtwm_model.network.library_imports` (its docstring says how and why that is exact);
- **torchvision and scipy**, which the libraries import whenever they are installed and
  inference never calls: transformers' image utilities import ``torchvision.transforms`` (they
  come in with diffusers' single-file loaders), and diffusers' flow-match scheduler imports
  ``scipy.stats`` for its beta sigmas, which the sampler never asks for. Measured after
  ``import torch`` in a fresh process: importing torchvision adds 142 MiB PSS (53 MiB private;
  most of the rest is its CUDA kernels' library), ``scipy.stats`` 52 MiB (39 private); with
  both hidden the model process held 707 MiB RSS / 689 PSS after ``benchmarks/node_memory.py``'s
  replay instead of 776 / 757. The project needs both elsewhere (LPIPS in the evaluation, the
  statistics), so they stay installed; :func:`hide_unused_packages` hides them from the process
  that only predicts (the node's model process, :mod:`dtwm_ros.model_process`).

Two more, **transformers and peft**, are deferred rather than hidden when the checkpoint has no
LoRA (:func:`deferred_packages`): diffusers imports peft whenever it is installed, and peft
imports transformers, but a dense checkpoint (the bundled tiny default) never calls peft, and the
UMT5 text encoder is loaded only when a prompt misses the prompt cache
(``dtwm_model.network.text``). Measured after ``import torch`` in a fresh process, the
libraries' import took 628 MiB RSS / 392 private with them and 580 / 348 without. They are
hidden only while the libraries are imported, so diffusers' availability checks answer "not
installed" (it builds no peft integration, which a dense model never uses), and they can be
imported again right after: a prompt missing from the cache imports transformers then, once.

Hiding wraps the standard path finder in ``sys.meta_path``: for a hidden top-level package it
finds nothing, so ``importlib.util.find_spec`` (the libraries' availability checks) answers
None and ``import torchvision`` raises ``ModuleNotFoundError``, as if it were not installed. A
library update that needs one of them at inference fails with that error in the model process;
``DTWM_FULL_IMPORTS=1`` then brings back main's way (everything imported, the real
``torch._dynamo``). This module imports no torch, so the hiding can come first.
"""

from __future__ import annotations

import contextlib
import importlib.machinery
import os
import sys

FULL_IMPORTS_ENV = "DTWM_FULL_IMPORTS"
"""Set to 1 to import the libraries as they come: the real ``torch._dynamo``, nothing hidden."""
UNUSED_AT_INFERENCE = ("torchvision", "scipy")
"""Top-level packages the model process hides (see the module docstring)."""
DEFERRED_WITHOUT_LORA = ("peft", "transformers")
"""Top-level packages the model process leaves unimported while it imports the libraries for a
checkpoint without LoRA (:func:`deferred_packages`)."""


def full_imports() -> bool:
    return os.environ.get(FULL_IMPORTS_ENV, "").strip() not in ("", "0")


class _HidingPathFinder:
    """The standard path finder, blind to ``hidden`` top-level packages."""

    def __init__(self, inner, hidden: frozenset[str]):
        self.inner, self.hidden = inner, hidden

    def find_spec(self, fullname, path=None, target=None):
        if fullname.partition(".")[0] in self.hidden:
            return None
        return self.inner.find_spec(fullname, path, target)

    def __getattr__(self, name):  # invalidate_caches, find_distributions (importlib.metadata)
        return getattr(self.inner, name)


def hide_unused_packages(names: tuple[str, ...] = UNUSED_AT_INFERENCE) -> tuple[str, ...]:
    """Hide ``names`` from this process's imports; returns what is hidden (nothing with
    ``DTWM_FULL_IMPORTS=1``). Raises RuntimeError if one of them is already imported: hidden
    then, the libraries would find it half there."""
    if full_imports():
        return ()
    loaded = sorted(n for n in names if n in sys.modules)
    if loaded:
        raise RuntimeError(f"hide_unused_packages: {loaded} already imported; hide them first")
    finder = _hiding_finder()
    if not finder.hidden:
        finder.hidden = frozenset(names)
        return tuple(names)
    finder.hidden = finder.hidden | frozenset(names)
    return tuple(sorted(finder.hidden))


def _hiding_finder() -> _HidingPathFinder:
    """This process's hiding finder, put in place of the standard path finder at first use."""
    for i, finder in enumerate(sys.meta_path):
        if isinstance(finder, _HidingPathFinder):
            return finder
        if finder is importlib.machinery.PathFinder:
            sys.meta_path[i] = _HidingPathFinder(finder, frozenset())
            return sys.meta_path[i]
    raise RuntimeError("lean_imports: the standard path finder is not in sys.meta_path")


@contextlib.contextmanager
def deferred_packages(names: tuple[str, ...] = DEFERRED_WITHOUT_LORA):
    """Hide ``names`` while the block runs (it imports the libraries), then make them
    importable again; yields what was hidden: nothing with ``DTWM_FULL_IMPORTS=1`` or when one
    of them is already imported (then the libraries find it anyway). Names hidden for good
    (:func:`hide_unused_packages`) stay hidden."""
    if full_imports() or any(n in sys.modules for n in names):
        yield ()
        return
    finder = _hiding_finder()
    added = frozenset(names) - finder.hidden
    finder.hidden = finder.hidden | added
    try:
        yield tuple(n for n in names if n in added)
    finally:
        finder.hidden = finder.hidden - added

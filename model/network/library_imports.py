"""The network's diffusers and transformers imports, with torch's compiler deferred until used.

Why: diffusers and transformers touch ``torch._dynamo`` at import time -- three decorators
(``diffusers.utils.torch_utils``: ``allow_in_graph``; ``diffusers.hooks.*``:
``torch.compiler.disable``; ``transformers.integrations.deepgemm``: ``assume_constant_result``)
and one class (``transformers.masking_utils``: ``TransformGetItemToIndex``, a context used only
for masks built from custom mask functions, which the UMT5 text encoder does not pass). Touching
them imports all of ``torch._dynamo`` (~900 modules, triton and ``torch._inductor.config`` with
them): measured by ``benchmarks/node_memory.py``, importing the model code costs ~100 MiB more
resident with it (~30 MiB of that private; most of the rest is triton's library, clean pages
loaded for nothing) and ~2 s more CPU, in every process that loads the model (sympy, which it
pulls in too, comes anyway with transformers' ``torch.distributed.tensor``). So while the
libraries are imported a stand-in ``torch._dynamo`` answers for those names, and it is removed
right after:

- the decorators only tell the compiler how to trace the function they wrap; called eagerly a
  decorated function runs exactly its own body, so the stand-in returns the function itself.
  Nothing in this project compiles in a process that predicts or trains (no ``torch.compile`` in
  ``model/``, ``dtwm_ros/``, ``evaluation/``). A process that compiles later still can (the
  real module loads then), but diffusers' ``WanTransformerBlock`` has lost its
  ``allow_in_graph`` hint, so ``benchmarks/train_throughput.py --compile`` should run with
  ``DTWM_FULL_IMPORTS=1`` to compile exactly what it compiled before;
- the class is a forwarder: used, it imports the real one (and with it the real
  ``torch._dynamo``) and hands over, so a custom-mask caller gets exactly what it got before;
  so is ``torch._dynamo.utils.is_compile_supported`` (torchvision's ``roi_align`` asks it only
  while compiling);
- a later ``import torch._dynamo`` or ``torch.compile`` loads the real module, as before.

Scope: only while ``compiler_free_imports()`` is open: this module's own import, which brings
every library module inference needs (the sampler's scheduler too), and the load of
``AutoencoderKLWan`` (the full-size codec only). Only when ``torch._dynamo`` is not already
imported (then the libraries get the real one), and not at all with ``DTWM_FULL_IMPORTS=1`` in
the environment (main's way; ``benchmarks/node_memory.py --way both`` measures the two). A
thread importing something else that uses ``torch._dynamo`` in that same second would see the
stand-in too; in the node that import runs once, at the first configure, while the executor
threads only decode messages. Any other ``torch._dynamo`` name or submodule asked for while the
stand-in is up is an AttributeError / ImportError naming it, so a library update that needs
more fails loudly here instead of running with a stand-in.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.abc
import importlib.machinery
import sys
import types

import torch

from .lean_imports import FULL_IMPORTS_ENV, full_imports

DYNAMO = "torch._dynamo"
DECORATORS = ("disable", "allow_in_graph", "assume_constant_result")
"""The ``torch._dynamo`` decorators the libraries apply at import time (see the docstring)."""
FORWARDED = {f"{DYNAMO}._trace_wrapped_higher_order_op": {"TransformGetItemToIndex": "class"},
             f"{DYNAMO}.utils": {"is_compile_supported": "function"}}
"""Submodule -> the names the libraries import from it (a class or a function); each is a
forwarder to the real one."""


def _identity(fn=None, *args, **kwargs):
    """``decorator(fn, ...)`` -> fn; ``decorator(...)`` without a function -> a decorator."""
    if callable(fn):
        return fn
    return lambda f: f


def _forwarder(module: str, name: str, kind: str):
    """The real ``module.name``, imported at first use: a class whose instances are the real
    class's, or a function that calls the real function."""

    def real():
        return getattr(importlib.import_module(module), name)

    if kind == "class":
        forwarder = type(name, (), {"__new__": lambda cls, *a, **k: real()(*a, **k)})
    else:
        def forwarder(*args, **kwargs):
            return real()(*args, **kwargs)
    forwarder.__name__ = forwarder.__qualname__ = name
    forwarder.__module__ = __name__
    return forwarder


class _StandIn(types.ModuleType):
    """``torch._dynamo`` or a submodule of it while the libraries are imported."""

    def __init__(self, name: str, names: dict[str, object]):
        super().__init__(name, "stand-in while the libraries are imported (library_imports)")
        self.__path__: list[str] = []  # a package, so its submodules come to _StandInFinder
        self.__dict__.update(names)

    def __getattr__(self, name: str):
        raise AttributeError(
            f"{self.__name__}.{name} was asked for at import time; {__name__} stands in only "
            f"for {DECORATORS} and {FORWARDED} (set {FULL_IMPORTS_ENV}=1 to import the "
            f"libraries with the real torch._dynamo)")


class _StandInFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Serves the ``FORWARDED`` submodules' stand-ins; refuses every other dynamo submodule."""

    def __init__(self):
        self.made: dict[str, _StandIn] = {}

    def find_spec(self, fullname, path=None, target=None):
        if not fullname.startswith(DYNAMO + "."):
            return None
        if fullname not in FORWARDED:
            raise ImportError(f"{fullname} was imported at import time; {__name__} stands in "
                              f"only for {sorted(FORWARDED)} (set {FULL_IMPORTS_ENV}=1)")
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec):
        names = {n: _forwarder(spec.name, n, kind) for n, kind in FORWARDED[spec.name].items()}
        self.made[spec.name] = _StandIn(spec.name, names)
        return self.made[spec.name]

    def exec_module(self, module) -> None:
        pass


@contextlib.contextmanager
def compiler_free_imports():
    """Imports inside get the stand-in ``torch._dynamo`` (see the module docstring)."""
    if full_imports() or DYNAMO in sys.modules:
        yield
        return
    stand_in = _StandIn(DYNAMO, dict.fromkeys(DECORATORS, _identity))
    finder = _StandInFinder()
    sys.modules[DYNAMO] = stand_in
    sys.meta_path.insert(0, finder)
    try:
        yield
    finally:
        sys.meta_path.remove(finder)
        for name, module in [(DYNAMO, stand_in), *finder.made.items()]:
            if sys.modules.get(name) is module:
                del sys.modules[name]
        if torch.__dict__.get("_dynamo") is stand_in:  # an `import torch._dynamo.x` binds it
            delattr(torch, "_dynamo")


with compiler_free_imports():
    # transformers' modeling code (the UMT5 text encoder's) comes in with diffusers' loaders,
    # unless it is deferred (lean_imports.deferred_packages; then at first use, __getattr__)
    from diffusers import FlowMatchEulerDiscreteScheduler, WanTransformer3DModel
    from diffusers.models.attention_dispatch import dispatch_attention_fn
    from diffusers.models.transformers.transformer_wan import _get_qkv_projections

UMT5_NAMES = ("UMT5Config", "UMT5EncoderModel")
"""transformers' text-encoder classes, imported at first use (:func:`__getattr__`)."""


def __getattr__(name: str):
    """``UMT5Config`` / ``UMT5EncoderModel`` from transformers, imported (compiler-free) when first
    asked for: the model process of a checkpoint without LoRA imports diffusers without
    transformers (``lean_imports.deferred_packages``) and needs the text encoder only when a
    prompt misses the cache. Elsewhere diffusers has already imported transformers."""
    if name not in UMT5_NAMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    with compiler_free_imports():  # transformers' lazy module imports the classes' code here
        import transformers

        globals().update({n: getattr(transformers, n) for n in UMT5_NAMES})
    return globals()[name]

__all__ = ["DECORATORS", "FORWARDED", "FULL_IMPORTS_ENV", "FlowMatchEulerDiscreteScheduler",
           "UMT5_NAMES", "WanTransformer3DModel", "_get_qkv_projections", "compiler_free_imports",
           "dispatch_attention_fn", "full_imports"]

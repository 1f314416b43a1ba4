"""The registry of tactile pathways: the one list of variant names (lerobot-style plug-ins).

A variant is a ``TactilePathway`` subclass registered under its name::

    from dtwm_model.network.variants import register_pathway
    from dtwm_model.network.variants.dtwm import FootprintPathway

    @register_pathway("my_variant")
    class MyPathway(FootprintPathway):
        ...

after which ``TactileConfig(variant="my_variant")`` validates, ``DTWMTransformer`` builds it,
and training, checkpoints and the predictor run it like a built-in one (a checkpoint of it
loads wherever the registering module has been imported). The built-in variants register
themselves when ``dtwm_model.network.variants`` is imported, which Python does before this
module (its parent package) so the list is complete whenever this module is in use; it imports
nothing itself, so the variants can import it without a circle.
"""

from __future__ import annotations

from typing import Any, Callable

_PATHWAYS: dict[str, type] = {}


def register_pathway(name: str) -> Callable[[type], type]:
    """Class decorator: register a ``TactilePathway`` subclass as variant ``name`` (and set
    its ``name``). A name already taken by another class is refused."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"register_pathway: variant name must be an identifier, got {name!r}")

    def decorate(cls: type) -> type:
        taken = _PATHWAYS.get(name)
        if taken is not None and taken is not cls:
            raise ValueError(f"register_pathway: variant {name!r} is already "
                             f"{taken.__module__}.{taken.__qualname__}")
        cls.name = name
        _PATHWAYS[name] = cls
        return cls

    return decorate


def variant_names() -> tuple[str, ...]:
    """Every registered variant, in registration order (the built-in ones first)."""
    return tuple(_PATHWAYS)


def pathway_class(name: str) -> type:
    """The class registered as ``name``; ``KeyError`` naming the registered ones otherwise."""
    if name not in _PATHWAYS:
        raise KeyError(f"tactile variant {name!r} is not registered (have {sorted(_PATHWAYS)})")
    return _PATHWAYS[name]


def build_tactile_pathway(cfg: Any, dim: int):
    """The pathway ``cfg.variant`` (a ``TactileConfig``) at token width ``dim``."""
    return pathway_class(cfg.variant)(cfg, dim)

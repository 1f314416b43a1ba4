"""Tactile variants as plug-ins: one module per variant, each registered by name.

=================  ==================================================================
``dtwm``           the paper's pathway: per-hand embedding, Gaussian footprint, injector
``control``        capacity-matched control: the reading zeroed before the embedding
``pathway_off``    a DTWM checkpoint evaluated with lambda = 0
``taxel_contact``  DTWM fed per-taxel contact (``dtwm_data.tactile_edits.taxel_contact``)
``contact_bit``    DTWM fed one contact bit per hand (``tactile_edits.contact_bits``)
``touchworld``     the control plus the grids drawn as panels in the skeleton video
``feelworld``      one global gated feature per hand (uniform footprint)
``vtwm``           VT-WM: one appended token per latent frame and hand
=================  ==================================================================

The shared interface, footprint and embedding live in ``dtwm_model.network.tactile``; the numpy
rewrites of the data-side variants in ``dtwm_data.tactile_edits``; the registry (the one list
of names, ``variant_names()``) in :mod:`.registry`. docs/VARIANTS.md compares them.
"""

# Importing each module registers its variant; the order is the order of ``variant_names()``.
from . import contact_bit, control, dtwm, feelworld, pathway_off, taxel_contact, touchworld, vtwm  # noqa: F401
from .registry import build_tactile_pathway, pathway_class, register_pathway, variant_names

__all__ = ["build_tactile_pathway", "pathway_class", "register_pathway", "variant_names"]

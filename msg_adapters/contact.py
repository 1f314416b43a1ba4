"""One hand's contact state at ``t_K``: the record the diagnostics, the planner message and the
planner listener all read, so the three can never disagree on what a hand is doing.

A hand not in contact holds nothing it could release: its release probabilities are 0. Unknown
values are NaN (``in_contact`` None); nothing non-finite other than NaN is accepted, so an
infinite force can never reach a planner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dtwm_data import keys


@dataclass(frozen=True)
class HandContact:
    """Contact summary of one hand over the observed window."""

    hand: str
    """``left`` or ``right``."""
    in_contact: bool | None
    """In contact at ``t_K``; None when unknown (no pressure reading)."""
    force: float = math.nan
    """Sum of normalised pressure taxels at ``t_K``."""
    force_trend: float = math.nan
    """Observed force trend over the window (per frame)."""
    contact_area: float = math.nan
    """Share of on-hand taxels pressed at ``t_K``, in [0, 1]."""
    release_probability: float = math.nan
    """Probability in [0, 1] that the hand releases within predicted frames 1-16."""
    release_probability_chunk2: float = math.nan
    """The same for predicted frames 17-32."""

    def __post_init__(self):
        if self.hand not in keys.HANDS:
            raise ValueError(f"HandContact.hand must be one of {keys.HANDS}, got {self.hand!r}")
        for name in ("force", "force_trend", "contact_area", "release_probability",
                     "release_probability_chunk2"):
            value = float(getattr(self, name))
            if math.isinf(value):
                raise ValueError(f"HandContact.{name} ({self.hand}) must be finite or NaN, "
                                 f"got {value}")
            object.__setattr__(self, name, value)
        for name in ("release_probability", "release_probability_chunk2"):
            p = getattr(self, name)
            if not math.isnan(p) and not 0.0 <= p <= 1.0:
                raise ValueError(f"HandContact.{name} ({self.hand}) must be in [0, 1], got {p}")
        if self.in_contact is not None:
            object.__setattr__(self, "in_contact", bool(self.in_contact))

    @classmethod
    def unknown(cls, hand: str) -> "HandContact":
        """A hand with no usable reading."""
        return cls(hand=hand, in_contact=None)

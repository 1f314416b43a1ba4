"""One hand's contact state at ``t_K``: the record the diagnostics, the planner message and the
planner listener all read, so the three can never disagree on what a hand is doing.

A hand not in contact holds nothing it could release: its release probabilities are 0 (the
slip warning's probabilities are the warning model's own, see ``dtwm_data.slip_warning``: a
hand about to grasp can still drop within 1 s). Unknown
values are NaN (``in_contact`` None); nothing non-finite other than NaN is accepted, so an
infinite force can never reach a planner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dtwm_data import keys

WARNING_FIELDS = ("slip_p_05", "slip_p_10", "release_p_05", "release_p_10", "time_to_event_s")
"""The slip warning's fields, in ``dtwm_data.slip_warning.OUTPUTS`` order."""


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
    slip_p_05: float = math.nan
    """Slip warning (``dtwm_data.slip_warning``): probability in [0, 1] that the held object
    slips (moves relative to the hand) within 0.5 s of ``t_K``."""
    slip_p_10: float = math.nan
    """The same within 1.0 s."""
    release_p_05: float = math.nan
    """Probability in [0, 1] that the hand lets go (any release, a slip included) within 0.5 s."""
    release_p_10: float = math.nan
    """The same within 1.0 s."""
    time_to_event_s: float = math.nan
    """Expected seconds from ``t_K`` to the next let-go, given one within 2 s (>= 0)."""

    def __post_init__(self):
        if self.hand not in keys.HANDS:
            raise ValueError(f"HandContact.hand must be one of {keys.HANDS}, got {self.hand!r}")
        for name in ("force", "force_trend", "contact_area", "release_probability",
                     "release_probability_chunk2", *WARNING_FIELDS):
            value = float(getattr(self, name))
            if math.isinf(value):
                raise ValueError(f"HandContact.{name} ({self.hand}) must be finite or NaN, "
                                 f"got {value}")
            object.__setattr__(self, name, value)
        for name in ("release_probability", "release_probability_chunk2", *WARNING_FIELDS[:4]):
            p = getattr(self, name)
            if not math.isnan(p) and not 0.0 <= p <= 1.0:
                raise ValueError(f"HandContact.{name} ({self.hand}) must be in [0, 1], got {p}")
        if self.time_to_event_s < 0:
            raise ValueError(f"HandContact.time_to_event_s ({self.hand}) must be >= 0 or NaN, "
                             f"got {self.time_to_event_s}")
        if self.in_contact is not None:
            object.__setattr__(self, "in_contact", bool(self.in_contact))

    def with_warning(self, values) -> "HandContact":
        """This record with the slip warning's five values (``WARNING_FIELDS`` order)."""
        from dataclasses import replace

        return replace(self, **{name: float(v) for name, v in zip(WARNING_FIELDS, values)})

    @classmethod
    def unknown(cls, hand: str) -> "HandContact":
        """A hand with no usable reading."""
        return cls(hand=hand, in_contact=None)

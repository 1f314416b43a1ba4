"""How many held-out clips (and seeds) a DTWM - control comparison needs, from a pilot's scores.

Model of the seed-paired per-clip difference of run (seed) s on clip c::

    d[c, s] = delta + b[s] + u[c] + e[c, s]

with a seed effect b (variance ``var_seed``: a whole run is better or worse), a clip effect u
(``var_clip``: some clips favour one model whatever the seed) and the interaction / residual e
(``var_resid``). They are estimated from a pilot with R seeds and N clips by the two-way ANOVA
without replication (expected mean squares; a negative estimate is set to 0)::

    var_resid = MS_resid
    var_clip  = (MS_clip - MS_resid) / R
    var_seed  = (MS_seed - MS_resid) / N

The protocol's interval (:mod:`dtwm_eval.stats`) resamples clips of the per-clip differences
averaged over S seeds, whose variance across clips is ``var_clip + var_resid / S`` (the seed
effect is shared by every clip and cancels from that spread), so its half-width is

    h(N, S) = z * sqrt((var_clip + var_resid / S) / N),    z = Phi^-1(0.975) = 1.96

and the interval is narrower than an effect delta (h <= delta: an effect of exactly that size
excludes zero) from

    N >= z^2 (var_clip + var_resid / S) / delta^2

clips; for power 1 - beta to detect delta replace z by z + Phi^-1(1 - beta) (0.84 for 80%).
The seed effect does not shrink with clips: the difference between two *sets* of S seeds has a
standard error of at least sqrt(var_seed / S), so S >= z^2 var_seed / delta^2 seeds are needed
before the verdict can be read as one about the variants rather than about the seeds drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm

from .claims import column, seed_paired
from .scores import ScoreTable


@dataclass(frozen=True)
class Pilot:
    """Variance components of a seed-paired difference, from a pilot."""

    metric: str
    """Score column."""
    mean_diff: float
    """Mean of d over the pilot's clips and seeds (A - B)."""
    baseline_mean: float
    """Mean of B (the control) over the same cells: the scale of a relative effect."""
    clips: int
    """Clips with a finite score for both models in every common seed."""
    seeds: int
    """Common seeds."""
    var_clip: float
    var_seed: float
    var_resid: float

    def half_width(self, clips: int, seeds: int, level: float = 0.95) -> float:
        z = norm.ppf(0.5 + level / 2)
        return float(z * math.sqrt((self.var_clip + self.var_resid / seeds) / clips))

    def clips_needed(self, effect: float, seeds: int, level: float = 0.95, power: float | None = None) -> int:
        """Smallest N with z' * sqrt((var_clip + var_resid / S) / N) <= |effect|; z' = z for
        "interval narrower than the effect", z + Phi^-1(power) for that power."""
        z = norm.ppf(0.5 + level / 2) + (norm.ppf(power) if power else 0.0)
        if effect == 0:
            raise ValueError("the effect size must be non-zero")
        return max(2, math.ceil(z * z * (self.var_clip + self.var_resid / seeds) / effect ** 2))

    def seeds_needed(self, effect: float, level: float = 0.95) -> int:
        """Smallest S with z * sqrt(var_seed / S) <= |effect| (the seed term alone)."""
        z = norm.ppf(0.5 + level / 2)
        return max(1, math.ceil(z * z * self.var_seed / effect ** 2))


def seed_clip_matrix(table: ScoreTable, metric: str, a: str, b: str, split=None
                     ) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(N, R) differences a - b and (N, R) b values, complete clips only, for the common runs."""
    col = column(table, metric)
    if col is None:
        raise ValueError(f"no column {metric!r} in the scores")
    paired, runs = seed_paired(table, a, b, split)
    if not runs:
        raise ValueError(f"{a} and {b} have no run in common")
    va, vb = paired.values(col, a, split), paired.values(col, b, split)
    clips = sorted({c for c, _ in va})
    rows_d, rows_b = [], []
    for c in clips:
        da = [va.get((c, r), np.nan) for r in runs]
        db = [vb.get((c, r), np.nan) for r in runs]
        if np.isfinite(da).all() and np.isfinite(db).all():
            rows_d.append(np.subtract(da, db))
            rows_b.append(db)
    return np.array(rows_d), np.array(rows_b), runs


def estimate(table: ScoreTable, metric: str, a: str = "dtwm", b: str = "control", split=None,
             clip_ids: set[str] | None = None) -> Pilot:
    """Variance components of the seed-paired difference a - b on ``metric`` (two-way ANOVA),
    over ``clip_ids`` only when given (a stratum)."""
    if clip_ids is not None:
        table = ScoreTable(r for r in table.rows if r["clip_id"] in clip_ids)
    d, base, runs = seed_clip_matrix(table, metric, a, b, split)
    n, r = d.shape if d.ndim == 2 else (0, 0)
    if n < 3:
        raise ValueError(f"{metric}: {n} clips with scores of both models in every common run")
    grand = d.mean()
    ss_clip = r * ((d.mean(axis=1) - grand) ** 2).sum()
    ss_seed = n * ((d.mean(axis=0) - grand) ** 2).sum()
    ss_resid = ((d - grand) ** 2).sum() - ss_clip - ss_seed
    ms_clip = ss_clip / (n - 1)
    if r > 1:
        ms_resid = ss_resid / ((n - 1) * (r - 1))
        var_seed = max(0.0, (ss_seed / (r - 1) - ms_resid) / n)
    else:  # one seed: clip and residual cannot be told apart; all spread counts as clip variance
        ms_resid, var_seed = 0.0, float("nan")
    return Pilot(column(table, metric), float(grand), float(base.mean()), n, r,
                 max(0.0, (ms_clip - ms_resid) / r), var_seed, float(ms_resid))


def report(p: Pilot, effects: tuple[float, ...], seeds: int, relative: bool) -> list[str]:
    """Markdown lines: the pilot's components, then per effect the clips and seeds needed."""
    lines = [f"- `{p.metric}`: pilot of {p.clips} clips x {p.seeds} seeds; mean A − B {p.mean_diff:+.4g} "
             f"(control mean {p.baseline_mean:.4g}); var_clip {p.var_clip:.3g}, var_resid "
             f"{p.var_resid:.3g}, var_seed {p.var_seed:.3g}; with S = {seeds} seeds the 95% "
             f"half-width at {p.clips} clips would be {p.half_width(p.clips, seeds):.3g}"]
    for effect in effects:
        delta = effect * abs(p.baseline_mean) if relative else effect
        how = f"{effect:.0%} of the control's mean" if relative else "absolute"
        if not (np.isfinite(delta) and delta != 0):  # e.g. a control whose mean error is 0
            lines.append(f"  - δ = {delta:.4g} ({how}): no effect to plan for, n/a")
            continue
        seeds_text = f"{p.seeds_needed(delta)}" if np.isfinite(p.var_seed) else "n/a (one seed)"
        lines.append(f"  - δ = {delta:.4g} ({how}): clips for half-width <= δ "
                     f"**{p.clips_needed(delta, seeds)}**, "
                     f"for 80% power **{p.clips_needed(delta, seeds, power=0.8)}**; "
                     f"seeds for the seed term alone **{seeds_text}**")
    return lines

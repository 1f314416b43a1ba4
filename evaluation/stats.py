"""Clip-paired statistics (appendix "Evaluation protocol", "Statistical procedure").

The unit of pairing is the clip. A model with several runs is first averaged per clip over its
runs, then compared with the other model, so run-to-run variation is part of the estimate. The
mean of the per-clip differences gets a bootstrap interval (20,000 resamples, fixed generator,
2.5 / 97.5 percentiles of the resampled means); above 400 clips the normal approximation is used.
Run-to-run variation is reported separately by pairing every run of one model with every run of
the other.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np
from scipy.stats import bootstrap, norm

BOOTSTRAP_RESAMPLES = 20_000
BOOTSTRAP_SEED = 0
NORMAL_ABOVE = 400  # clips; above this the normal approximation replaces the bootstrap
LEVEL = 0.95


@dataclass(frozen=True)
class Interval:
    """A mean difference with its interval."""

    mean: float
    """Mean of the per-clip differences."""
    low: float
    """Lower bound (2.5th percentile for the 95% level)."""
    high: float
    """Upper bound (97.5th percentile for the 95% level)."""
    n: int
    """Number of paired clips."""
    method: str
    """'bootstrap' or 'normal'."""

    def excludes_zero(self) -> bool:
        return self.low > 0 or self.high < 0


def _finite(diff: Iterable[float]) -> np.ndarray:
    d = np.asarray(list(diff) if not isinstance(diff, np.ndarray) else diff, dtype=np.float64)
    return d[np.isfinite(d)]


def bootstrap_ci(
    diff: Sequence[float] | np.ndarray,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    level: float = LEVEL,
    chunk: int = 1000,
) -> Interval:
    """Percentile bootstrap of the mean (``scipy.stats.bootstrap``, method 'percentile'):
    ``resamples`` resamples of the clips with replacement, drawn ``chunk`` at a time from
    ``numpy.random.default_rng(seed)``; NaN entries are dropped first. One clip gives the
    degenerate interval [x, x] (scipy needs two)."""
    d = _finite(diff)
    n = len(d)
    if n == 0:
        return Interval(float("nan"), float("nan"), float("nan"), 0, "bootstrap")
    m = float(d.mean())
    if n == 1:
        return Interval(m, m, m, 1, "bootstrap")
    res = bootstrap((d,), np.mean, n_resamples=resamples, batch=chunk, vectorized=True,
                    confidence_level=level, method="percentile", rng=np.random.default_rng(seed))
    ci = res.confidence_interval
    return Interval(m, float(ci.low), float(ci.high), n, "bootstrap")


def bootstrap_median(x: Sequence[float] | np.ndarray, rng: np.random.Generator,
                     resamples: int = 2000) -> tuple[float, float, float]:
    """(median, low, high): the median of ``x`` and its 95 % percentile-bootstrap interval,
    ``resamples`` resamples drawn from ``rng``; NaN bounds for fewer than two values. The
    benchmarks' timing figures (a median is robust to the machine's slow moments)."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        return float(np.median(x)), float("nan"), float("nan")
    meds = np.median(rng.choice(x, size=(resamples, len(x)), replace=True), axis=1)
    return float(np.median(x)), float(np.percentile(meds, 2.5)), float(np.percentile(meds, 97.5))


def normal_ci(diff: Sequence[float] | np.ndarray, level: float = LEVEL) -> Interval:
    """Normal approximation: mean +- z * s / sqrt(n) with the sample standard deviation."""
    d = _finite(diff)
    n = len(d)
    if n < 2:
        m = float(d.mean()) if n else float("nan")
        return Interval(m, float("nan"), float("nan"), n, "normal")
    half = norm.ppf(0.5 + level / 2.0) * d.std(ddof=1) / np.sqrt(n)
    m = float(d.mean())
    return Interval(m, m - half, m + half, n, "normal")


def mean_difference_ci(
    diff: Sequence[float] | np.ndarray,
    normal_above: int = NORMAL_ABOVE,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    level: float = LEVEL,
) -> Interval:
    """The paper's interval: bootstrap up to ``normal_above`` clips, normal approximation above."""
    d = _finite(diff)
    if len(d) > normal_above:
        return normal_ci(d, level)
    return bootstrap_ci(d, resamples, seed, level)


# ---------------------------------------------------------------------- pairing helpers
def average_over_runs(values: Mapping[tuple[str, str], float]) -> dict[str, float]:
    """``{(clip_id, run): value}`` -> ``{clip_id: mean over runs}``, NaN runs left out
    (a clip whose runs are all NaN is absent)."""
    acc: dict[str, list[float]] = defaultdict(list)
    for (clip, _run), v in values.items():
        if np.isfinite(v):
            acc[clip].append(float(v))
    return {clip: float(np.mean(v)) for clip, v in acc.items() if v}


def paired(a: Mapping[str, float], b: Mapping[str, float]) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Clips scored (finite) for both models, sorted, with the two aligned value vectors."""
    ids = sorted(k for k in a.keys() & b.keys() if np.isfinite(a[k]) and np.isfinite(b[k]))
    return ids, np.array([a[k] for k in ids], dtype=np.float64), np.array([b[k] for k in ids], dtype=np.float64)


def paired_difference(a: Mapping[str, float], b: Mapping[str, float], **ci_kwargs) -> Interval:
    """Interval of the mean per-clip difference a - b over the clips both define."""
    _, va, vb = paired(a, b)
    return mean_difference_ci(va - vb, **ci_kwargs)


def mean_std_over_runs(run_means: Sequence[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof=1, NaN for one run) of per-run means."""
    r = _finite(run_means)
    if len(r) == 0:
        return float("nan"), float("nan")
    return float(r.mean()), float(r.std(ddof=1)) if len(r) > 1 else float("nan")


def run_pairing_wins(
    runs_a: Sequence[float], runs_b: Sequence[float], lower_is_better: bool = True
) -> tuple[int, int]:
    """Every run of A against every run of B: (pairings A wins, pairings compared). Ties lose."""
    a, b = _finite(runs_a), _finite(runs_b)
    better = a[:, None] < b[None, :] if lower_is_better else a[:, None] > b[None, :]  # (|A|, |B|)
    return int(better.sum()), int(better.size)


def win_share(a: Mapping[str, float], b: Mapping[str, float], higher_is_better: bool) -> float:
    """Share of paired clips on which ``a`` scores strictly better than ``b``."""
    _, va, vb = paired(a, b)
    if len(va) == 0:
        return float("nan")
    return float(np.mean(va > vb if higher_is_better else va < vb))

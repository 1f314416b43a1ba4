"""The paper's claims, each in the paper's own direction, tested on per-clip score files.

Every :class:`Claim` carries the sentence of the paper that makes it and the section it is in;
the test is the seed-paired, clip-paired difference A - B with the protocol's 95% interval
(:mod:`dtwm_eval.stats`), where the claim says "A is better than B" (``better`` = what better
means for the metric). Each claim is tested on all clips and on every stratum given
(:mod:`dtwm_eval.strata`; the touch-relevant stratum is where the paper's argument puts the gain).

Seed pairing: run r of every variant starts from the same seed, and with a randomly initialised
tiny backbone the seed moves every model's score more than the variant does, so a difference
uses only the runs both models have (their per-clip scores averaged over those runs first).

Verdicts, always relative to the paper's direction: ``agrees with the paper`` (the interval
excludes zero on the paper's side), ``paper's sign, interval includes 0``, ``opposite sign,
interval includes 0``, ``contradicts the paper`` (the interval excludes zero on the other side),
``not testable: <why>``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import stats
from .scores import ScoreTable

ALL = "all clips"


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, stated so that it reads "A is better than B on ``metric``"."""

    key: str
    """Stable identifier (claims.json)."""
    text: str
    """The claim in words, in the paper's direction."""
    a: str
    """Model expected to be better."""
    b: str
    """Model expected to be worse."""
    metric: str
    """Metric key of A ('lpips' and 'lpips_hand' resolve to the LPIPS columns present)."""
    better: str
    """'lower' or 'higher': what better means for ``metric``."""
    quote: str
    """The paper's sentence that makes the claim (LaTeX macros as in the source)."""
    section: str
    """Where the sentence is."""
    metric_b: str | None = None
    """B's metric when it differs from A's (the blur check compares one model's two columns)."""
    basis: str = "paper"
    """'paper': the paper states it; 'argument': our metric for what the paper's argument
    implies but the paper does not measure."""

    def __post_init__(self):
        if self.better not in ("lower", "higher"):
            raise ValueError(f"claim {self.key}: better must be 'lower' or 'higher', got {self.better!r}")
        if self.basis not in ("paper", "argument"):
            raise ValueError(f"claim {self.key}: basis must be 'paper' or 'argument'")

    @property
    def sign(self) -> int:
        """Sign of A - B the paper expects."""
        return -1 if self.better == "lower" else 1

    def direction(self, labels: dict | None = None) -> str:
        lab = labels or {}
        op = "<" if self.better == "lower" else ">"
        mb = self.metric_b or self.metric
        a = lab.get(self.a, self.a) + (f" ({self.metric})" if self.metric_b else "")
        b = lab.get(self.b, self.b) + (f" ({mb})" if self.metric_b else "")
        return f"{a} {op} {b}"


def verdict(ci: stats.Interval, sign: int) -> str:
    if not np.isfinite(ci.mean) or ci.n < 2:
        return "not testable: fewer than 2 paired clips"
    right = ci.mean * sign > 0
    if ci.excludes_zero():
        return "agrees with the paper" if right else "contradicts the paper"
    return "paper's sign, interval includes 0" if right else "opposite sign, interval includes 0"


def column(table: ScoreTable, metric: str) -> str | None:
    """The score column of a metric key: LPIPS keys take the suffix present (the random-trunk
    stand-in is ``*_random_backbone``); None when absent."""
    candidates = [metric, metric + "_random_backbone"] if metric.startswith("lpips") else [metric]
    return next((c for c in candidates if table.has(c)), None)


def _run_order(run: str) -> tuple:
    """Runs in number order (run 10 after run 9); labels that are not numbers after them."""
    return (0, int(run), "") if run.isdigit() else (1, 0, run)


def seed_paired(table: ScoreTable, a: str, b: str, split=None) -> tuple[ScoreTable, list[str]]:
    """(a's and b's rows of their common runs only, with every other row; the common runs)."""
    common = sorted(set(table.runs(a, split)) & set(table.runs(b, split)), key=_run_order)
    rows = [r for r in table.rows if r["model"] not in (a, b) or r["run"] in common]
    return ScoreTable(rows), common


def _not_testable(c: Claim, subset: str, why: str) -> dict:
    return {"claim": c.key, "subset": subset, "verdict": f"not testable: {why}"}


def check_claim(table: ScoreTable, c: Claim, subsets: dict[str, set[str] | None],
               split=None) -> list[dict]:
    """One result row per subset (name -> clip ids; None = all clips)."""
    col_a, col_b = column(table, c.metric), column(table, c.metric_b or c.metric)
    missing = [m for m in (c.a, c.b) if m not in table.models()]
    if missing or col_a is None or col_b is None:
        why = (f"no scores of {', '.join(missing)}" if missing else
               f"no column {c.metric if col_a is None else c.metric_b} in the scores")
        return [_not_testable(c, s, why) for s in subsets]
    paired, runs = seed_paired(table, c.a, c.b, split)
    ids, va, vb = stats.paired(paired.per_clip(col_a, c.a, split), paired.per_clip(col_b, c.b, split))

    def row(name: str, mask: np.ndarray) -> dict:
        ci = stats.mean_difference_ci(va[mask] - vb[mask])
        return {"claim": c.key, "subset": name, "a": c.a, "b": c.b, "metric": col_a,
                "metric_b": col_b, "runs": runs, "mean_a": float(va[mask].mean()),
                "mean_b": float(vb[mask].mean()), "diff": ci.mean, "low": ci.low,
                "high": ci.high, "n": ci.n, "verdict": verdict(ci, c.sign)}

    return _rows_by_subset(c, ids, subsets, row)


def _rows_by_subset(c: Claim, ids, subsets: dict[str, set[str] | None], row) -> list[dict]:
    """``row(name, clip mask over ids)`` per subset, or a not-testable row where fewer than two
    paired clips fall in it."""
    out = []
    for name, keep in subsets.items():
        mask = np.array([keep is None or i in keep for i in ids], dtype=bool)
        out.append(_not_testable(c, name, f"{int(mask.sum())} paired clips") if mask.sum() < 2
                   else row(name, mask))
    return out


def horizon_rows(table: ScoreTable, c: Claim, subsets: dict[str, set[str] | None],
                 split=None, first: int = 16, window: int = 36) -> list[dict]:
    """The gap (B - A, positive = A better) per frame after the first chunk minus the gap within
    it, per clip; frames 17-36 recovered from the cumulative means as (36 m36 - 16 m16) / 20."""
    full, w16 = column(table, c.metric), column(table, f"{c.metric}_w{first}")
    if full is None or w16 is None or not {c.a, c.b} <= set(table.models()):
        return [_not_testable(c, s, f"needs {c.metric} and its w{first} column for both models")
                for s in subsets]
    paired, runs = seed_paired(table, c.a, c.b, split)
    early, late = {}, {}
    for m in (c.a, c.b):
        f_, w_ = paired.per_clip(full, m, split), paired.per_clip(w16, m, split)
        early[m] = w_
        late[m] = {k: (window * f_[k] - first * w_[k]) / (window - first) for k in f_ if k in w_}
    ids, ea, eb = stats.paired(early[c.a], early[c.b])
    _, la, lb = stats.paired({k: late[c.a][k] for k in ids}, {k: late[c.b][k] for k in ids})
    sgn = c.sign  # a gap in A's favour is positive
    gap1, gap2 = sgn * (ea - eb), sgn * (la - lb)

    def row(name: str, mask: np.ndarray) -> dict:
        ci = stats.mean_difference_ci(gap2[mask] - gap1[mask])
        g1, g2 = float(gap1[mask].mean()), float(gap2[mask].mean())
        # growth of a gap in B's favour does not support the claim, whatever its interval
        v = verdict(ci, +1) if g2 > 0 else f"not supported: {c.a} not ahead after the first chunk"
        return {"claim": c.key, "subset": name, "a": "later gap", "b": "first-chunk gap",
                "metric": full, "runs": runs, "mean_a": g2, "mean_b": g1,
                "ratio": g2 / g1 if g1 != 0 else float("nan"), "diff": ci.mean,
                "low": ci.low, "high": ci.high, "n": ci.n, "verdict": v}

    return _rows_by_subset(c, ids, subsets, row)


def subsets_of(strata: dict[str, str] | None, names: tuple[str, ...]) -> dict[str, set[str] | None]:
    """{ALL: None} plus the clip ids of each named stratum (none without strata)."""
    out: dict[str, set[str] | None] = {ALL: None}
    for name in names if strata else ():
        out[name] = {c for c, s in strata.items() if s == name}
    return out


def analyse(table: ScoreTable, groups: dict[str, tuple[Claim, ...]], strata: dict[str, str] | None,
            split=None, claim_strata: tuple[str, ...] = ("touch_relevant",),
            gap_group: str | None = None, gap_strata: tuple[str, ...] = ()) -> dict:
    """Every claim on all clips and on ``claim_strata``; the claims of ``gap_group`` also on every
    stratum of ``gap_strata`` (the DTWM - control difference per stratum)."""
    subsets = subsets_of(strata, claim_strata)
    result = {"groups": {}, "clips": len({r["clip_id"] for r in table.select(split=split).rows}),
              "strata_counts": {s: sum(v == s for v in strata.values()) for s in
                                dict.fromkeys((*claim_strata, *gap_strata))} if strata else {}}
    for name, claims in groups.items():
        rows = []
        for c in claims:
            fn = horizon_rows if c.key == "horizon" else check_claim
            rows.append({"claim": c, "results": fn(table, c, subsets, split)})
        result["groups"][name] = rows
    if gap_group and strata:
        per = subsets_of(strata, gap_strata)
        result["strata_gap"] = [{"claim": c, "results": check_claim(table, c, per, split)}
                                for c in groups[gap_group] if c.key != "horizon"]
    return result

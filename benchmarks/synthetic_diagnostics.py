"""Diagnostics of the synthetic reproduction: where touch should matter (the DTWM - control gap
split by what happens at the hands), how far each trained pathway moved from its zero
initialisation, and the seed-paired training loss (does touch fit the training clips better?).

The synthetic world plants the touch effect in the contact events (the force trend sets the
release hazard; a released hand moves away). A clip whose hands keep their contact state over
the 36 predicted frames gives touch little to say beyond what the frames show, so a touch
benefit should concentrate on clips where some hand's contact state changes. The strata are
taken from the clip's own glove readings (frames 0-48; contact as ``dtwm_data.contact_stats``
defines it), i.e. from the ground-truth future: they explain where a gap comes from, they are
not something a model could condition on.

Runs of different variants with the same seed see the same clips, observation lengths,
timesteps and noise at every step, so their logged training losses are paired step by step:
their difference measures the variant, not the draw. A variant that fits its training clips
better but predicts held-out clips worse is memorising what its extra input carries.

Used by ``reproduce_synthetic.py`` (``claims.md`` sections "Where touch should matter" and
"Training loss, seed-paired").
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dtwm_data import keys

STRATA = ("contact state changes in the predicted window", "no contact change",
          "a hand in contact at frame 12 releases")


def contact_strata(in_contact: np.ndarray, last_observed: int = keys.OBSERVED_K
                   ) -> dict[str, bool]:
    """(F, 2) per-frame contact of one clip -> {stratum: bool}."""
    c = np.asarray(in_contact, dtype=bool)
    future = c[last_observed + 1:]  # (F - K - 1, 2)
    change = bool((future != c[last_observed][None]).any())
    release = bool((c[last_observed][None] & ~future).any())
    return dict(zip(STRATA, (change, not change, release)))


def clip_strata(clips_root: Path, clip_ids) -> dict[str, dict[str, bool]]:
    """clip id -> {stratum: bool} from each clip's pressure grids."""
    from dtwm_data.channels import pressure_contact
    from dtwm_data.clips import ClipStore

    store = ClipStore(clips_root)
    out = {}
    for cid in clip_ids:
        if cid not in store:
            continue
        p = store.arrays(cid, [keys.CLIP_KEY_PRESSURE])[keys.CLIP_KEY_PRESSURE]  # (49, 2, 21, 21)
        out[cid] = contact_strata(pressure_contact(np.asarray(p, np.float64)).in_contact)
    return out


def stratum_gaps(table, col: str | None, split: str, strata: dict[str, dict[str, bool]],
                 a: str = "control", b: str = "dtwm") -> list[dict]:
    """Clip-paired mean of ``a - b`` within each stratum, with its bootstrap interval."""
    from dtwm_eval import stats

    if col is None or a not in table.models() or b not in table.models():
        return []
    ids, va, vb = stats.paired(table.per_clip(col, a, split), table.per_clip(col, b, split))
    rows = []
    for name in STRATA:
        keep = np.array([strata.get(c, {}).get(name, False) for c in ids], dtype=bool)
        if keep.sum() < 2:
            rows.append({"stratum": name, "n": int(keep.sum()), "diff": None})
            continue
        ci = stats.mean_difference_ci(va[keep] - vb[keep])
        rows.append({"stratum": name, "n": ci.n, "diff": ci.mean, "low": ci.low, "high": ci.high,
                     "mean_a": float(va[keep].mean()), "mean_b": float(vb[keep].mean())})
    return rows


def pathway_usage(checkpoint: Path) -> dict[str, float]:
    """Frobenius norms of the trained tactile weights that start at zero (injector projections,
    FeelWorld's gates aside, VT-WM's encoder output): 0 means the pathway never moved."""
    from safetensors.torch import load_file

    state = load_file(str(checkpoint / "model.safetensors"))
    out = {}
    for name, t in state.items():
        if name.startswith("tactile.") and (".proj.weight" in name or "encoder.3.weight" in name):
            out[name.removeprefix("tactile.")] = float(t.float().norm())
    return out


def read_losses(log: Path) -> dict[int, float]:
    """step -> logged training loss (the trainer's mean over its recent window)."""
    out = {}
    for line in Path(log).read_text().splitlines():
        if line.strip():
            row = json.loads(line)
            out[int(row["step"])] = float(row["loss"])
    return out


def paired_training_loss(log_a: Path, log_b: Path, from_fraction: float = 0.5) -> dict | None:
    """Mean logged loss of two same-seed runs over the common steps in the last
    ``1 - from_fraction`` of training, and of their difference (a - b)."""
    a, b = read_losses(log_a), read_losses(log_b)
    steps = sorted(set(a) & set(b))
    if not steps:
        return None
    steps = [s for s in steps if s > from_fraction * steps[-1]]
    da, db = np.array([a[s] for s in steps]), np.array([b[s] for s in steps])
    return {"steps": [steps[0], steps[-1]], "points": len(steps), "mean_a": float(da.mean()),
            "mean_b": float(db.mean()), "diff": float((da - db).mean()),
            "share_a_lower": float((da < db).mean())}


def loss_markdown(rows: dict[str, dict]) -> list[str]:
    lines = ["", "## Training loss, seed-paired", "",
             "Logged training loss (flow-matching MSE, window means) over the second half of "
             "training, each variant against DTWM run for run (same seed: same clips, K, "
             "timesteps and noise at every step).", "",
             "| pair | run | steps | A | B | A − B | share of points A < B |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, r in rows.items():
        if r is None:
            continue
        lines.append(f"| {name} | {r['run']} | {r['steps'][0]}-{r['steps'][1]} | "
                     f"{r['mean_a']:.4f} | {r['mean_b']:.4f} | {r['diff']:+.4f} | "
                     f"{r['share_a_lower']:.2f} |")
    return lines


def strata_markdown(rows: list[dict], col: str, usage: dict[str, dict[str, float]]) -> list[str]:
    def f(v):
        return "n/a" if v is None else f"{v:+.4f}"

    lines = ["", "## Where touch should matter", "",
             f"Gap control − DTWM in `{col}` (positive = DTWM better), clip-paired, within strata "
             "taken from each clip's ground-truth glove readings (see "
             "`benchmarks/synthetic_diagnostics.py`).", "",
             "| stratum | clips | control | DTWM | control − DTWM [95% CI] |",
             "| --- | --- | --- | --- | --- |"]
    for r in rows:
        ci = "n/a" if r["diff"] is None else f"{f(r['diff'])} [{f(r['low'])}, {f(r['high'])}]"
        lines.append(f"| {r['stratum']} | {r['n']} | {f(r.get('mean_a'))} | {f(r.get('mean_b'))} "
                     f"| {ci} |")
    if usage:
        lines += ["", "Norm of the zero-initialised tactile output weights after training (how far "
                  "the pathway moved from doing nothing):", "",
                  "| run | weights | mean norm | max norm |", "| --- | --- | --- | --- |"]
        for run, norms in usage.items():
            v = list(norms.values())
            if v:
                lines.append(f"| {run} | {len(v)} | {np.mean(v):.4f} | {np.max(v):.4f} |")
    return lines

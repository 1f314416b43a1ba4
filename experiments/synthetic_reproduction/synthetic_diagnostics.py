"""Diagnostics of the synthetic reproduction: how far each trained pathway moved from its zero
initialisation, and the seed-paired training loss (does touch fit the training clips better?).

Runs of different variants with the same seed see the same clips, observation lengths,
timesteps and noise at every step, so their logged training losses are paired step by step:
their difference measures the variant, not the draw. A variant that fits its training clips
better but predicts held-out clips worse is memorising what its extra input carries.

Where touch should matter (the DTWM - control gap per touch stratum) is part of the claims
analysis (``dtwm_eval.strata``, ``dtwm_eval.claims``). Used by ``reproduce_synthetic.py``
(``claims.md`` sections "Pathway weights" and "Training loss, seed-paired").
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np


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


def usage_markdown(usage: dict[str, dict[str, float]]) -> list[str]:
    if not usage:
        return []
    lines = ["", "## Pathway weights", "", "Norm of the zero-initialised tactile output weights after "
             "training (how far the pathway moved from doing nothing):", "",
             "| run | weights | mean norm | max norm |", "| --- | --- | --- | --- |"]
    for run, norms in usage.items():
        v = list(norms.values())
        if v:
            lines.append(f"| {run} | {len(v)} | {np.mean(v):.4f} | {np.max(v):.4f} |")
    return lines


def run_diagnostics(trained: list[tuple[str, int]], run_dir: Callable[[str, int], Path],
                    logs: Path) -> tuple[dict, list[str]]:
    """Weight norms of every checkpoint and the seed-paired training loss of each variant
    against DTWM run for run (logs from the run folder, else from the results folder's
    ``training_logs/<variant>_run<r>.jsonl``); (JSON, markdown lines).

    A checkpoint's norms are kept as ``training_logs/<variant>_run<r>.norms.json``, so the
    analysis on a machine without the work folder still has them."""
    def norms(v: str, r: int) -> dict[str, float] | None:
        ckpt, kept = run_dir(v, r), logs / f"{v}_run{r}.norms.json"
        if (ckpt / "model.safetensors").is_file():
            found = pathway_usage(ckpt)
            kept.parent.mkdir(parents=True, exist_ok=True)
            kept.write_text(json.dumps(found, indent=2) + "\n")
            return found
        return json.loads(kept.read_text()) if kept.is_file() else None

    usage = {f"{v} run {r}": u for v, r in trained if (u := norms(v, r)) is not None}

    def log(v, r):
        for p in (run_dir(v, r) / "training_log.jsonl", logs / f"{v}_run{r}.jsonl"):
            if p.is_file():
                return p
        return None

    losses = {}
    for v, r in trained:
        a, b = log(v, r), log("dtwm", r)
        if v != "dtwm" and a and b:
            row = paired_training_loss(a, b)
            losses[f"{v} − dtwm, run {r}"] = row and {**row, "run": r}
    doc = {"pathway_weight_norms": usage, "training_loss_paired": losses}
    return doc, usage_markdown(usage) + loss_markdown(losses)

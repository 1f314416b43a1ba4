"""Text of the synthetic reproduction's outputs: the claims page, the README, the wall time per
stage and the power section (``reproduce_synthetic.py`` writes them; nothing here runs a stage).
"""

from __future__ import annotations

import os
import platform
import subprocess
from collections import defaultdict
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]

POWER_METRICS = ("hand_track_px", "hand_iou", "release_timing_agree", "hand_centroid_px", "lpips")


def superseded(out: Path) -> list[str]:
    """The hand-written ``SUPERSEDED.md`` of a results folder, to head every regenerated page."""
    note = out / "SUPERSEDED.md"
    return [note.read_text().rstrip(), ""] if note.is_file() else []


def claims_header(s, clips: int, metric: str | None, strata_counts: dict) -> list[str]:
    """Title and caveats of ``claims.md`` (``s``: the experiment's Settings)."""
    lines = [f"# Claims on the synthetic corpus ({s.steps()} training steps per run)", ""]
    if s.steps() < 500:
        lines += [f"**Smoke run: {s.steps()} steps per run. The numbers below test the pipeline, "
                  "not the claims.**", ""]
    others = [v for v in s.variants if v not in ("dtwm", "control", "pathway_off")]
    plan = (f"runs: {', '.join(v for v in ('dtwm', 'control') if v in s.variants)} {s.runs} each"
            + (f", {', '.join(others)} {s.variant_runs} each" if others else "")
            + ("; pathway_off = each DTWM checkpoint at lambda = 0" if "pathway_off" in s.variants else ""))
    lines += [f"Split `session_heldout`, {clips} clips; {plan}. "
              "Each claim states the paper's direction and quotes the paper's sentence. Differences "
              "are seed-paired (only the runs both models have; run r of every variant starts from "
              "seed r - 1) and clip-paired (per-clip scores averaged over those runs first), with "
              "95% bootstrap intervals (20,000 resamples, seed 0) as in the paper's protocol. Every "
              "claim is given on all clips and on the touch-relevant stratum.", ""]
    if strata_counts:
        lines += ["Strata from each clip's own glove readings (`dtwm_eval.strata`): " + ", ".join(
            f"{k} {v}" for k, v in strata_counts.items()) + " clips.", ""]
    else:
        lines += ["**No strata:** neither a clip cache nor `strata.csv`; claims on all clips only.", ""]
    if clips < 20:
        lines += [f"**Only {clips} clips: the intervals below are not informative.**", ""]
    if metric and metric.endswith("_random_backbone"):
        lines += ["**Metric caveat:** no ImageNet AlexNet weights were available, so every `lpips*` "
                  "column here is the evaluation suite's **random-trunk LPIPS stand-in** "
                  "(`*_random_backbone`): a random-feature perceptual distance with LPIPS's "
                  "calibrated head, *not* LPIPS. The hand-silhouette IoU, the hand-position error "
                  "from the frame-K position, the release-timing agreement and the sharpness ratio "
                  "are the metrics a blur cannot win.", ""]
    return lines


def run_means_lines(run_means: dict[str, dict[str, float]], col: str, runs: int, labels: dict) -> list[str]:
    lines = ["", f"## Mean {col} of each run (the seed spread)", "",
             "| model | " + " | ".join(f"run {r}" for r in range(1, runs + 1)) + " |",
             "| --- |" + " --- |" * runs]
    for model, per in run_means.items():
        cells = [f"{per[str(r)]:.4f}" if str(r) in per else "" for r in range(1, runs + 1)]
        lines.append(f"| {labels.get(model, model)} | " + " | ".join(cells) + " |")
    return lines


def power_lines(table, effects: tuple[float, ...], seeds: int, strata: dict[str, str] | None) -> list[str]:
    """Clips and seeds a DTWM - control comparison with ``seeds`` seeds per model needs, with
    this run as the pilot: on all clips, and within the touch-relevant stratum (the held-out
    clips to evaluate are then that stratum's count divided by its share)."""
    from dtwm_eval.power import estimate, report

    lines = ["", "## Power of DTWM − control (this run as the pilot)", "",
             "From the seed and clip variance of this run's per-clip scores (`dtwm_eval.power`: "
             f"N >= z² (var_clip + var_resid / S) / δ², S >= z² var_seed / δ²; planned S = {seeds}). "
             "δ is an input: the effect the touch oracle predicts (`benchmarks/touch_oracle.py`); "
             "shown for " + ", ".join(f"{e:.0%}" for e in effects) + " of the control's mean. Rerun "
             "`python -m dtwm_eval.commands.power --scores scores/*.csv --effect-rel E` with the "
             "oracle's figure. The percentile bootstrap itself needs about 30 clips to hold its "
             "coverage, so a smaller N means \"at least 30\"."]
    touch = {c for c, v in (strata or {}).items() if v == "touch_relevant"}
    subsets = {"all clips": None, **({"touch-relevant clips": touch} if len(touch) >= 3 else {})}
    for name, ids in subsets.items():
        share = f" ({len(ids)} of {len(strata)} held-out clips: divide N by {len(ids) / len(strata):.2f} " \
                "for the clips to evaluate)" if ids else ""
        lines += ["", f"{name}{share}:", ""]
        for m in POWER_METRICS:
            try:
                pilot = estimate(table, m, "dtwm", "control", "session_heldout", ids)
            except ValueError as e:
                lines.append(f"- `{m}`: skipped ({e})")
                continue
            lines += report(pilot, effects, seeds, relative=True)
    return lines


def stage_times(timings: dict[str, float]) -> list[str]:
    """Wall time per stage: data stages as recorded, training and evaluation per model."""
    groups: dict[str, list[float]] = defaultdict(list)
    for key, sec in timings.items():
        parts = key.split("/")
        if parts[0] == "train":
            groups[f"train {parts[1]}"].append(sec)
        elif parts[0] == "eval" and len(parts) == 4:  # eval/step<N>/<model>/run<r>
            groups[f"eval {parts[2]} ({parts[1]})"].append(sec)  # (a larger budget evaluates again)
        else:  # the data stages, tables, eval/held_frame
            groups[" ".join(parts)].append(sec)
    lines = ["| stage | runs | seconds per run | seconds |", "| --- | --- | --- | --- |"]
    for name, secs in groups.items():
        lines.append(f"| {name} | {len(secs)} | {np.mean(secs):.0f} | {np.sum(secs):.0f} |")
    total = sum(timings.values())
    lines.append(f"| **all stages** | | | **{total:.0f}** ({total / 3600:.2f} h) |")
    return lines


def run_readme(s, me: str, flags: str, timings: dict[str, float], note: str | None = None) -> str:
    return "\n".join([
        *superseded(s.out),
        f"# Synthetic-corpus reproduction ({s.steps()} steps per run)", "",
        "Made by one command (resumable; rerunning skips what is finished, a larger "
        "`--budget-steps` continues every run from its checkpoint):", "",
        f"    python {me} {flags}", "",
        "Every command it ran, in order and exactly, is in `commands.sh`; settings, seeds, versions "
        "and stage timings in `manifest.json`.", "",
        f"- budget: {s.steps()} optimizer steps of batch {s.batch_size} for every variant; DTWM and "
        f"control {s.runs} runs, every other variant {s.variant_runs};",
        f"- seeds: corpus and splits {s.seed}; run r of every variant {s.seed} + r - 1 (initial "
        f"weights and data/K/noise draws); evaluation noise {s.eval_seed} for every model; "
        "bootstrap 0;",
        "- `claims.md` / `claims.json`: each claim in the paper's direction with its sentence, "
        "seed- and clip-paired intervals and verdicts, on all clips and on the touch-relevant "
        "stratum; DTWM − control per stratum; the power of that comparison;",
        "- `strata.csv`, `strata/*.txt`: each held-out clip's stratum and events from its glove "
        "readings (`dtwm_eval.strata`);",
        "- `tables/`: `dtwm tables --spec table_spec.json` on `scores/*.csv` (the paper's layouts; "
        "models averaged over their runs; columns per stratum); `tables_run1/`: run 1 of every model;",
        "- `scores/<model>_run<r>.csv`: per-clip scores of each evaluation;",
        "- `NOTES.md` (written by hand after a run, when present): the reading of the results;",
        "- `training_logs/`, `contact_table.md`, `summary.json` (split counts), `parameters.json`.", "",
        "## Wall time per stage (this machine)", "", *stage_times(timings), "",
        *([f"Note: {note}", ""] if note else [])])


def parameters_doc() -> dict:
    """Tactile parameters per variant at tiny and full size (meta device), with the paper's."""
    from dtwm_model.network.config import ModelConfig
    from dtwm_model.network.loading import PAPER_TACTILE, tactile_by_variant

    doc = {cfg: tactile_by_variant(ModelConfig.preset(cfg)) for cfg in ("tiny", "full")}
    return {**doc, "paper_full": PAPER_TACTILE}


def versions() -> dict:
    import diffusers
    import torch

    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True,
                                text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = None
    return {"python": platform.python_version(), "torch": torch.__version__,
            "diffusers": diffusers.__version__, "numpy": np.__version__, "platform": platform.platform(),
            "cpus": os.cpu_count(), "git_commit": commit}


HELD_METRICS = (("psnr", 1), ("ssim", 1), ("hand_iou", 1), ("hand_track_px", -1), ("lpips", -1))
"""(metric, +1 when higher is better) of the held-frame comparison."""


def held_frame_lines(table, held, split: str, labels: dict, strata: dict[str, str] | None) -> list[str]:
    """Every model (its runs averaged per clip) minus the held frame, clip-paired with the
    protocol's 95% interval, on all clips and on the touch-relevant ones."""
    from dtwm_eval.claims import column
    from dtwm_eval.stats import mean_difference_ci, paired

    touch = {c for c, v in (strata or {}).items() if v == "touch_relevant"}
    lines = ["", "## Against the held frame (frame K repeated at the clip's resolution, no model)", "",
             "Model − held frame, each model's runs averaged per clip, clip-paired 95% interval; "
             "**bold** when the model is better with the interval excluding 0, *(worse)* when it "
             "is worse with the interval excluding 0. Models predict at their own resolution "
             "(96 x 128 for the tiny preset) and are upsampled to the scored 320 x 432, as `dtwm eval` "
             "does; the held frame is at the clip's resolution.", ""]
    for name, ids in (("all clips", None), ("touch-relevant clips", touch or None)):
        if name != "all clips" and ids is None:
            continue
        cols = [(m, sign, column(table, m), column(held, m)) for m, sign in HELD_METRICS]
        cols = [c for c in cols if c[2] and c[3]]
        floor = {hcol: {k: v for k, v in held.per_clip(hcol, "held_frame", split).items()
                        if ids is None or k in ids} for _, _, _, hcol in cols}
        lines += [f"{name}:", "", "| model | " + " | ".join(c[2] for c in cols) + " |",
                  "| --- |" + " --- |" * len(cols)]
        for model in table.models():
            cells = []
            for m, sign, col, hcol in cols:
                a = {k: v for k, v in table.per_clip(col, model, split).items() if ids is None or k in ids}
                _, va, vb = paired(a, floor[hcol])
                ci = mean_difference_ci(va - vb)
                text = f"{ci.mean:+.3f} [{ci.low:+.3f}, {ci.high:+.3f}]"
                better = ci.low > 0 if sign > 0 else ci.high < 0
                worse = ci.high < 0 if sign > 0 else ci.low > 0
                cells.append(f"**{text}**" if better else f"{text} *(worse)*" if worse else text)
            lines.append(f"| {labels.get(model, model)} | " + " | ".join(cells) + " |")
        means = [f"{col} {np.mean(list(floor[hcol].values())):.3f}" for _, _, col, hcol in cols]
        lines += ["", "Held frame means: " + ", ".join(means) + ".", ""]
    return lines

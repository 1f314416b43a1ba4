"""Hand-behaviour, radar, sanity, photometric-probe and sharpness tables.

Companions of :mod:`dtwm_eval.tables` (same :class:`~dtwm_eval.tables.Context`): appendix
tables "Hand behavior" and "Metrics of the teaser", "PSNR and SSIM improve when the prediction
is blurred", the photometric probe and the sharpness ratios.
"""

from __future__ import annotations

import numpy as np

from . import stats
from .hand_metrics import HAND_METRICS
from .hand_tracks import TRACK_METRICS
from .table_render import Cell, Table, bold_best, fmt
from .tables import METRICS, Context, TableSkipped, _n_clips, _value_cells

RADAR_METRICS = ("lpips", "lpips_hand", "hand_iou", "hand_centroid_px", "hand_dtw_px", "flow_dir")
HAND_ROWS = ("hand_iou", "hand_centroid_px", "hand_area_ratio", "hand_dtw_px", "flow_dir", "flow_mag_ratio",
             "hand_track_px", "release_timing_agree", "release_onset_err")
HAND_LABELS = {
    "hand_iou": "silhouette IoU ↑", "hand_centroid_px": "centroid distance (px) ↓",
    "hand_area_ratio": "silhouette area ratio (ideal 1)", "hand_dtw_px": "trajectory DTW (px) ↓",
    "flow_dir": "flow direction agreement ↑", "flow_mag_ratio": "flow magnitude ratio (ideal 1)",
    "hand_track_px": "track error from the frame-K position (px) ↓",
    "release_timing_agree": "release-timing agreement ↑", "release_onset_err": "departure onset error (frames) ↓",
}


def _hand_splits(ctx: Context) -> list[str]:
    return list(ctx.compare)


def hand_table(ctx: Context) -> Table:
    """tab:hand:app: hand-behaviour metrics of method and baseline, clip-paired difference."""
    spec = ctx.spec
    ctx.need(spec.method, spec.baseline)
    splits = _hand_splits(ctx)
    rows_keys = [k for k in HAND_ROWS if ctx.has(k)]
    if not rows_keys:
        raise TableSkipped("no hand-behaviour columns in the scores")
    models = [spec.baseline, spec.method]
    n = _n_clips(ctx, spec.method, splits)
    t = Table("tab:hand", f"Hand-behaviour metrics over the scored window on {n:,} clips, clip-paired.",
              ["Metric", spec.label(spec.baseline), spec.label(spec.method), "difference", "95% interval"],
              [(f"{spec.label(spec.method)} against {spec.label(spec.baseline)}", 4)])
    rows = []
    for k in rows_keys:
        d = METRICS[k].digits + (1 if k == "hand_dtw_px" else 0)
        cells = _value_cells(ctx, k, models, splits)
        for c, m in zip(cells, models):
            c.text = fmt(ctx.mean(k, m, splits), d)
        ci = ctx.diff(k, spec.method, spec.baseline, splits)
        rows.append([Cell(HAND_LABELS[k])] + cells + [
            Cell(fmt(ci.mean, d, signed=True)), Cell(f"[{fmt(ci.low, d, True)}, {fmt(ci.high, d, True)}]")])
    t.add_section(rows)
    t.notes.append("Frames (and both hands) are averaged within each clip before pooling over clips; "
                   "ratios are total predicted over total ground-truth amounts per clip.")
    return t


def radar_table(ctx: Context) -> Table:
    """tab:radar:app: the six metrics of the radar chart for every visual-tactile model."""
    spec = ctx.spec
    models = ctx.models(spec.others) or ctx.models((spec.baseline,))
    models += ctx.models((spec.method,))
    keys_ = [k for k in RADAR_METRICS if ctx.has(k)]
    if len(models) < 2 or not keys_:
        raise TableSkipped("the radar table needs two models with scores")
    splits = _hand_splits(ctx)
    n = _n_clips(ctx, models[-1], splits)
    t = Table("tab:radar", f"The six metrics of the radar chart on the {n:,}-clip set, averaged over clips.",
              ["Model"] + [ctx.header(k) for k in keys_])
    cells = [[] for _ in models]
    for k in keys_:
        col = _value_cells(ctx, k, models, splits)
        for i, c in enumerate(col):
            if k.startswith("lpips"):  # three places, as in the paper's radar table
                c.text = fmt(ctx.mean(k, models[i], splits), 3)
            cells[i].append(c)
    rows = [[Cell(spec.label(m))] + c for m, c in zip(models, cells)]
    t.add_section(rows[:-1])
    t.add_section(rows[-1:])
    t.notes += ctx.notes()
    return t


def radar_values(ctx: Context) -> dict[str, dict[str, float]]:
    """``{model: {metric: mean}}`` of :func:`radar_table` (for the figure)."""
    spec = ctx.spec
    models = (ctx.models(spec.others) or ctx.models((spec.baseline,))) + ctx.models((spec.method,))
    splits = _hand_splits(ctx)
    return {m: {k: ctx.mean(k, m, splits) for k in RADAR_METRICS if ctx.has(k)} for m in models}


# ------------------------------------------------------------------------ sanity
def _blur_tags(ctx: Context) -> list[tuple[float, str]]:
    out = []
    for c in ctx.scores.columns:
        if c.startswith("psnr_blur") and ctx.scores.has(c):
            tag = c[len("psnr_"):]
            sigma = float(tag[len("blur"):].replace("p", "."))
            out.append((sigma, tag))
    return sorted(out)


def sanity_table(ctx: Context) -> Table:
    """tab:sanity: the two models, blurred versions of the method, and the reconstruction."""
    spec = ctx.spec
    ctx.need(spec.method)
    splits = _hand_splits(ctx)
    keys_ = [k for k in ("lpips", "psnr", "ssim") if ctx.has(k)]
    tags = _blur_tags(ctx)
    if not tags:
        raise TableSkipped("no blur columns: score with --blur-sigmas 1 2 3")
    recon = ctx.spec.reconstruction
    entries = [(spec.label(m), m, "") for m in ctx.models((spec.baseline, spec.method))]
    entries += [(f"{spec.label(spec.method)}, Gaussian blur σ = {s:g}", spec.method, tag) for s, tag in tags]
    recon_rows = ctx.models((recon,))
    entries += [(spec.label(recon), recon, "")] if recon_rows else []
    n = _n_clips(ctx, spec.method, splits)
    t = Table("tab:sanity", f"PSNR and SSIM improve when the prediction is blurred; LPIPS penalizes blur "
              f"({n:,} clips; best value of each column in bold).",
              ["Prediction"] + [ctx.header(k) for k in keys_])
    values = {k: [] for k in keys_}
    for _, model, tag in entries:
        for k in keys_:
            col = k if not tag else (f"lpips_{tag}" if k == "lpips" else f"{k}_{tag}")
            values[k].append(ctx.mean(col, model, splits) if ctx.has(col) else np.nan)
    cells = {k: [Cell(fmt(v, 3 if k != "psnr" else 2)) for v in values[k]] for k in keys_}
    for k in keys_:
        bold_best(cells[k], values[k], METRICS[k].better == "lower")
    rows = [[Cell(label)] + [cells[k][i] for k in keys_] for i, (label, _, _) in enumerate(entries)]
    n_models = len(ctx.models((spec.baseline, spec.method)))
    t.add_section(rows[:n_models])
    t.add_section(rows[n_models : n_models + len(tags)])
    if recon_rows:
        t.add_section(rows[n_models + len(tags):])
    for s, tag in tags:
        share = {k: stats.win_share(ctx.per_clip(f"{k}_{tag}", spec.method, splits),
                                    ctx.per_clip(k, spec.method, splits), higher_is_better=True)
                 for k in ("psnr", "ssim")}
        t.notes.append(f"σ = {s:g}: the blurred prediction scores higher on PSNR on {fmt(100 * share['psnr'], 0)}% "
                       f"of the clips and on SSIM on {fmt(100 * share['ssim'], 0)}%.")
    t.notes += ctx.notes()
    return t


def probe_table(ctx: Context) -> Table:
    """Photometric probe: the PSNR gap before and after matching mean/std or blurring both,
    and each model's contrast, saturation and brightness offsets from the ground truth."""
    spec = ctx.spec
    ctx.need(spec.method, spec.baseline)
    if not ctx.has("psnr_matched"):
        raise TableSkipped("no probe columns: score with --photometric-probe")
    splits = _hand_splits(ctx)
    models = [spec.baseline, spec.method]
    t = Table("tab:probe", "Photometric probe: where the PSNR gap between the models comes from "
              "(grey levels are prediction minus ground truth).",
              ["Quantity", spec.label(spec.baseline), spec.label(spec.method), "difference"])
    raw = ctx.diff("psnr", spec.method, spec.baseline, splits)
    rows = []
    for k, label in (("psnr", "PSNR (dB)"), ("psnr_matched", "PSNR, mean/std matched (dB)"),
                     ("psnr_bothblur", "PSNR, both blurred (dB)"), ("contrast_diff", "contrast (grey levels)"),
                     ("saturation_diff", "saturation (grey levels)"), ("brightness_diff", "brightness (grey levels)")):
        if not ctx.has(k):
            continue
        ci = ctx.diff(k, spec.method, spec.baseline, splits)
        rows.append([Cell(label)] + [Cell(fmt(ctx.mean(k, m, splits), 2)) for m in models]
                    + [Cell(fmt(ci.mean, 2, signed=True))])
        if k in ("psnr_matched", "psnr_bothblur") and raw.mean:
            share = 1.0 - ci.mean / raw.mean
            what = "matching mean/std" if k == "psnr_matched" else "blurring both"
            t.notes.append(f"{fmt(100 * share, 0)}% of the {fmt(raw.mean, 2, True)} dB gap disappears after {what}.")
    t.add_section(rows)
    return t


def sharpness_table(ctx: Context) -> Table:
    """Sharpness: mean per-clip ratio of generated to ground-truth Laplacian variance."""
    spec = ctx.spec
    if not ctx.has("sharpness_ratio"):
        raise TableSkipped("no sharpness column")
    splits = _hand_splits(ctx)
    models = ctx.models((spec.baseline, *spec.others, "dtwm_gate_zero", spec.method))
    t = Table("tab:sharpness", "Sharpness: variance of the Laplacian, generated over ground truth "
              "(1 = as sharp as the ground truth).", ["Model", "sharpness ratio", "clips"])
    cells = _value_cells(ctx, "sharpness_ratio", models, splits)
    t.add_section([[Cell(spec.label(m)), c, Cell(str(len(ctx.per_clip("sharpness_ratio", m, splits))))]
                   for m, c in zip(models, cells)])
    if spec.method in models and spec.baseline in models:
        ci = ctx.diff("sharpness_ratio", spec.method, spec.baseline, splits)
        t.notes.append(f"{spec.label(spec.method)} − {spec.label(spec.baseline)}: {fmt(ci.mean, 3, True)} "
                       f"[{fmt(ci.low, 3, True)}, {fmt(ci.high, 3, True)}] ({ci.method}, {ci.n} clips).")
    return t


assert set(HAND_ROWS) == set(HAND_METRICS) | set(TRACK_METRICS)

"""The paper's tables from per-clip score files (appendix "Complete results", "PSNR and SSIM").

Every number comes from :class:`dtwm_eval.scores.ScoreTable`: a model's per-clip scores are
averaged over its runs, means are over clips, and differences are clip-paired with the
interval of :func:`dtwm_eval.stats.mean_difference_ci`. Which model is the method, which the
baseline, and which split is which is a :class:`TableSpec` (JSON-loadable); tables whose
models or splits are absent from the scores are skipped with the reason.

LPIPS columns scored with a random AlexNet trunk (``lpips_random_backbone``) are used only when
no real LPIPS column exists, and are then labelled as such in the header and the notes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from dtwm_data import keys
from dtwm_data.config_base import ConfigBase

from . import stats
from .horizon import block_means, chunk_label, frames_label
from .scores import RANDOM_SUFFIX, ScoreTable
from .table_render import Cell, Table, bold_best, fmt


class Metric(NamedTuple):
    label: str
    digits: int
    better: str
    """'lower', 'higher' or 'one' (ideal value one)."""


METRICS = {
    "lpips": Metric("LPIPS", 4, "lower"),
    "lpips_hand": Metric("LPIPS_hand", 4, "lower"),
    "psnr": Metric("PSNR", 2, "higher"),
    "ssim": Metric("SSIM", 4, "higher"),
    "hand_iou": Metric("IoU", 3, "higher"),
    "hand_centroid_px": Metric("centroid (px)", 1, "lower"),
    "hand_dtw_px": Metric("DTW (px)", 1, "lower"),
    "flow_dir": Metric("flow dir.", 3, "higher"),
    "hand_area_ratio": Metric("area ratio", 3, "one"),
    "flow_mag_ratio": Metric("flow mag. ratio", 3, "one"),
    "sharpness_ratio": Metric("sharpness ratio", 3, "higher"),
    "hand_track_px": Metric("track error from K (px)", 1, "lower"),
    "release_timing_agree": Metric("release timing agreement", 3, "higher"),
    "release_onset_err": Metric("onset error (frames)", 2, "lower"),
}
ARROW = {"lower": " ↓", "higher": " ↑", "one": " (ideal 1)"}

DEFAULT_LABELS = {
    "dtwm": "DTWM (ours)", "vision_only": "Vision-only baseline", "touchworld": "TouchWorld",
    "vt_wm": "VT-WM", "feelworld": "FeelWorld", "dtwm_gate_zero": "pathway disabled at inference",
    "contact_bit": "one contact bit per hand", "per_taxel_contact": "per-taxel contact, no force",
    "dtwm_reconstruction": "reconstruction of the observed frames",
}


@dataclass
class TableSpec(ConfigBase):
    """Which models and splits fill which table (defaults: the paper's model and split names)."""

    method: str = "dtwm"
    """Model name of the method ('ours')."""
    baseline: str = "vision_only"
    """Model name of the capacity-matched vision-only control."""
    others: tuple[str, ...] = ("touchworld", "vt_wm", "feelworld")
    """Other visual-tactile world models, in the comparison table's row order."""
    labels: dict = field(default_factory=dict)
    """Display label per model name (added to :data:`DEFAULT_LABELS`)."""
    params: dict = field(default_factory=dict)
    """Optional parameter count text per model (a 'Params' column when given)."""
    compare_splits: dict = field(default_factory=lambda: {
        f"{keys.SPLIT_SESSION_HELDOUT}_id": "ID", f"{keys.SPLIT_SESSION_HELDOUT}_ood": "OOD"})
    """Split name -> column-group label of the comparison, ablation and hand tables."""
    run_splits: dict = field(default_factory=lambda: {
        keys.SPLIT_HELDOUT_EPISODES: "Held-out episodes", keys.SPLIT_TRAINING_EPISODES: "Training episodes"})
    """Split name -> label of the three-run, per-run and horizon tables."""
    ablation: tuple = (("vision_only", "dtwm_gate_zero"), ("contact_bit", "per_taxel_contact", "dtwm"))
    """Row sections of the tactile-input ablation."""
    ablation_labels: dict = field(default_factory=lambda: {
        "vision_only": "zeroed reading (vision-only baseline)", "dtwm": "DTWM (ours, full reading)"})
    """Labels used in the ablation table only."""
    reconstruction: str | None = None
    """Model whose rows score the reconstruction of the observed frames (sanity table);
    default '<method>_reconstruction'."""

    def __post_init__(self):
        self.others = tuple(self.others)
        self.ablation = tuple(tuple(s) for s in self.ablation)
        if not self.method or not self.baseline or self.method == self.baseline:
            raise ValueError("TableSpec needs distinct method and baseline model names")
        if self.reconstruction is None:
            self.reconstruction = f"{self.method}_reconstruction"

    def label(self, model: str) -> str:
        return {**DEFAULT_LABELS, **self.labels}.get(model, model)

    @classmethod
    def load(cls, path: str | Path) -> "TableSpec":
        """A spec from a JSON file of its fields (``dtwm tables --spec``); errors name the file."""
        return cls.from_json(Path(path))


class TableSkipped(Exception):
    """A table cannot be made from these scores (the message says why)."""


class Context:
    """Scores + spec + the resolved columns, shared by the table builders."""

    def __init__(self, scores: ScoreTable, spec: TableSpec):
        self.scores, self.spec = scores, spec
        self.random_lpips = False
        present = set(scores.splits())
        self.compare = ({s: label for s, label in spec.compare_splits.items() if s in present}
                        or {s: s for s in scores.splits()})
        self.runsplits = {s: label for s, label in spec.run_splits.items() if s in present} or dict(self.compare)

    def col(self, key: str) -> str:
        """Score column of a metric; the random-backbone LPIPS column only if no real one."""
        if not key.startswith("lpips") or self.scores.has(key):
            return key
        if self.scores.has(key + RANDOM_SUFFIX):
            self.random_lpips = True
            return key + RANDOM_SUFFIX
        return key

    def header(self, key: str, arrow: bool = True) -> str:
        m = METRICS[key.split("_w")[0] if key.startswith("lpips_w") else key]
        random = key.startswith("lpips") and self.col(key).endswith(RANDOM_SUFFIX)
        return m.label + (" (random backbone)" if random else "") + (ARROW[m.better] if arrow else "")

    def has(self, key: str, model: str | None = None, splits=None) -> bool:
        rows = self.scores.select(model=model, split=splits)
        return rows.has(self.col(key))

    def per_clip(self, key: str, model: str, splits) -> dict[str, float]:
        return self.scores.per_clip(self.col(key), model, splits)

    def mean(self, key: str, model: str, splits) -> float:
        v = list(self.per_clip(key, model, splits).values())
        return float(np.mean(v)) if v else float("nan")

    def diff(self, key: str, a: str, b: str, splits) -> stats.Interval:
        return stats.paired_difference(self.per_clip(key, a, splits), self.per_clip(key, b, splits))

    def models(self, wanted) -> list[str]:
        present = set(self.scores.models())
        return [m for m in wanted if m in present]

    def need(self, *models: str) -> None:
        missing = [m for m in models if m not in set(self.scores.models())]
        if missing:
            raise TableSkipped(f"no scores for model(s) {missing}")

    def notes(self) -> list[str]:
        if not self.random_lpips:
            return []
        return ["LPIPS columns marked 'random backbone' were computed with a randomly initialised "
                "AlexNet trunk: a pipeline check, not an LPIPS figure."]


def _value_cells(ctx: Context, key: str, models: list[str], splits) -> list[Cell]:
    values = [ctx.mean(key, m, splits) for m in models]
    cells = [Cell(fmt(v, METRICS[key].digits)) for v in values]
    better = METRICS[key].better
    if better == "one":
        bold_best(cells, [abs(v - 1.0) for v in values], lower_is_better=True)
    else:
        bold_best(cells, values, lower_is_better=better == "lower")
    return cells


def _n_clips(ctx: Context, model: str, splits) -> int:
    return len({r["clip_id"] for r in ctx.scores.select(model=model, split=splits).rows})


def _columns_by_model(ctx, models, groups: list[tuple[object, list[str]]]) -> list[list[Cell]]:
    """Rows of cells (one per model): for each (splits, metric keys) group, the model means."""
    per_model = [[] for _ in models]
    for splits, metric_keys in groups:
        for key in metric_keys:
            for i, c in enumerate(_value_cells(ctx, key, models, splits)):
                per_model[i].append(c)
    return per_model


def _undefined_note(ctx: Context, models: list[str], splits) -> str | None:
    col = ctx.col("lpips_hand")
    rows = [r for m in models for r in ctx.scores.select(model=m, split=splits).rows]
    if not rows or col not in ctx.scores.columns:
        return None
    n_nan = sum(1 for r in rows if not np.isfinite(r.get(col, np.nan)))
    return f"LPIPS_hand undefined (no usable skeleton) for {n_nan} of {len(rows)} scored rows." if n_nan else None


# ----------------------------------------------------------------------- comparison
def comparison_table(ctx: Context) -> Table:
    """tab:compare(:app): every model, LPIPS / LPIPS_hand / PSNR / SSIM per split, hand IoU and
    flow direction over all clips of those splits."""
    spec = ctx.spec
    first = ctx.models((spec.baseline, *spec.others))
    last = ctx.models((spec.method,))
    models = first + last
    if not models:
        raise TableSkipped("none of the comparison models has scores")
    pixel = [k for k in ("lpips", "lpips_hand", "psnr", "ssim") if ctx.has(k)]
    hand = [k for k in ("hand_iou", "flow_dir") if ctx.has(k)]
    all_splits = list(ctx.compare)
    groups = [(s, pixel) for s in ctx.compare] + ([(all_splits, hand)] if hand else [])
    params = bool(spec.params)
    columns = ["Model"] + (["Params"] if params else [])
    columns += [ctx.header(k) for _ in ctx.compare for k in pixel] + [ctx.header(k) for k in hand]
    ref = last[0] if last else models[0]
    head = [(f"{lab} ({_n_clips(ctx, ref, s):,} clips)", len(pixel)) for s, lab in ctx.compare.items()]
    if hand:
        head.append((f"Hand, all {_n_clips(ctx, ref, all_splits):,} clips", len(hand)))
    t = Table("tab:compare", "Prediction quality: every model on each split (means over clips; "
              "models with several runs averaged per clip over runs).", columns,
              ([("", 1)] if params else []) + head)
    cells = _columns_by_model(ctx, models, groups)
    rows = [[Cell(spec.label(m))] + ([Cell(spec.params.get(m, ""))] if params else []) + c
            for m, c in zip(models, cells)]
    t.add_section(rows[: len(first)]) if first else None
    t.add_section(rows[len(first):]) if last else None
    t.notes += [n for n in [_undefined_note(ctx, models, all_splits)] if n] + ctx.notes()
    return t


def difference_table(ctx: Context) -> Table:
    """Clip-paired differences of the method against every other model, with 95% intervals."""
    spec = ctx.spec
    ctx.need(spec.method)
    rivals = ctx.models((spec.baseline, *spec.others))
    if not rivals:
        raise TableSkipped("no model to compare the method with")
    keys_ = [k for k in ("lpips", "lpips_hand", "psnr", "ssim") if ctx.has(k)]
    t = Table("tab:compare:diff", f"{spec.label(spec.method)} minus each model, clip-paired "
              "(95% interval: bootstrap up to 400 clips, normal approximation above).",
              ["Comparison", "Split", "Metric", "Difference", "95% interval", "Relative", "Clips"])
    for rival in rivals:
        rows = []
        for split, lab in ctx.compare.items():
            for k in keys_:
                ci = ctx.diff(k, spec.method, rival, split)
                base = ctx.mean(k, rival, split)
                d = METRICS[k].digits
                rows.append([Cell(f"vs {spec.label(rival)}"), Cell(lab), Cell(ctx.header(k, arrow=False)),
                             Cell(fmt(ci.mean, d, signed=True)),
                             Cell(f"[{fmt(ci.low, d, True)}, {fmt(ci.high, d, True)}] ({ci.method})"),
                             Cell(fmt(100 * ci.mean / base, 1, True) + "%" if base else "–"), Cell(str(ci.n))])
        t.add_section(rows)
    t.notes += ctx.notes()
    return t


def ablation_table(ctx: Context) -> Table:
    """tab:input: the tactile-input variants, LPIPS and LPIPS_hand per split."""
    spec = ctx.spec
    sections = [ctx.models(s) for s in spec.ablation]
    sections = [s for s in sections if s]
    models = [m for s in sections for m in s]
    if len(models) < 2:
        raise TableSkipped(f"fewer than two of the ablation models {spec.ablation} have scores")
    metric_keys = [k for k in ("lpips", "lpips_hand") if ctx.has(k)]
    if not metric_keys:
        raise TableSkipped("no LPIPS columns in the scores")
    t = Table("tab:input", "Ablation of tactile input (lower is better).",
              ["Tactile input"] + [ctx.header(k, arrow=False) for _ in ctx.compare for k in metric_keys],
              [(f"{lab} ({_n_clips(ctx, models[-1], s):,} clips)", len(metric_keys)) for s, lab in ctx.compare.items()])
    cells = _columns_by_model(ctx, models, [(s, metric_keys) for s in ctx.compare])
    label = {**{m: spec.label(m) for m in models}, **spec.ablation_labels}
    i = 0
    for s in sections:
        t.add_section([[Cell(label[m])] + cells[i + j] for j, m in enumerate(s)])
        i += len(s)
    t.notes += ctx.notes()
    return t


# ------------------------------------------------------------------------ runs
def _run_keys(ctx: Context) -> list[str]:
    return [k for k in ("lpips", "lpips_hand", "psnr", "ssim") if ctx.has(k)]


def main_runs_table(ctx: Context) -> Table:
    """tab:main(:app): mean +- std over runs per model, and the clip-paired difference."""
    spec = ctx.spec
    ctx.need(spec.method, spec.baseline)
    metric_keys = _run_keys(ctx)
    models = [spec.baseline, spec.method]
    t = Table("tab:main", "Independent training runs per model: mean ± standard deviation over runs; "
              "the difference is clip-paired (per-clip scores averaged over runs first).",
              ["Model"] + [ctx.header(k) for _ in ctx.runsplits for k in metric_keys],
              [(lab, len(metric_keys)) for lab in ctx.runsplits.values()])
    rows = [[Cell(spec.label(m))] for m in models]
    diff_row, ci_row = [Cell("Difference")], [Cell("95% interval")]
    for split in ctx.runsplits:
        for k in metric_keys:
            d = METRICS[k].digits
            summary = [stats.mean_std_over_runs(list(ctx.scores.run_means(ctx.col(k), m, split).values()))
                       for m in models]
            cells = [Cell(f"{fmt(mu, d)} ± {fmt(sd, d)}" if np.isfinite(sd) else fmt(mu, d)) for mu, sd in summary]
            bold_best(cells, [mu for mu, _ in summary], METRICS[k].better == "lower")
            for r, c in zip(rows, cells):
                r.append(c)
            ci = ctx.diff(k, spec.method, spec.baseline, split)
            diff_row.append(Cell(fmt(ci.mean, d, signed=True)))
            ci_row.append(Cell(f"[{fmt(ci.low, d, True)}, {fmt(ci.high, d, True)}]"))
    t.add_section(rows)
    t.add_section([diff_row, ci_row])
    runs = {m: len(ctx.scores.runs(m)) for m in models}
    t.notes.append("runs: " + ", ".join(f"{spec.label(m)} {n}" for m, n in runs.items()))
    t.notes += ctx.notes()
    return t


def per_run_table(ctx: Context, key: str = "lpips") -> Table:
    """tab:perrun:app: the mean of each run, the mean over runs, and the run pairings won."""
    spec = ctx.spec
    ctx.need(spec.method, spec.baseline)
    if not ctx.has(key):
        raise TableSkipped(f"no {key} column")
    col, d = ctx.col(key), METRICS[key].digits
    means = {(s, m): ctx.scores.run_means(col, m, s) for s in ctx.runsplits for m in (spec.baseline, spec.method)}
    n_runs = max(len(v) for v in means.values())
    t = Table("tab:perrun", f"Mean {ctx.header(key, arrow=False)} of each independently trained run, and the "
              f"run comparisons (every run against every run) in which {spec.label(spec.method)} scores better.",
              [""] + ["control", spec.label(spec.method)] * len(ctx.runsplits),
              [(lab, 2) for lab in ctx.runsplits.values()])
    rows = []
    for i in range(n_runs):
        row = [Cell(f"run {i + 1}")]
        for s in ctx.runsplits:
            for m in (spec.baseline, spec.method):
                v = list(means[(s, m)].values())
                row.append(Cell(fmt(v[i], d) if i < len(v) else "–"))
        rows.append(row)
    t.add_section(rows)
    mean_row, win_row = [Cell("mean over runs")], [Cell(f"run comparisons won by {spec.label(spec.method)}")]
    for s in ctx.runsplits:
        for m in (spec.baseline, spec.method):
            mean_row.append(Cell(fmt(stats.mean_std_over_runs(list(means[(s, m)].values()))[0], d)))
        won, total = stats.run_pairing_wins(list(means[(s, spec.method)].values()),
                                            list(means[(s, spec.baseline)].values()),
                                            lower_is_better=METRICS[key].better == "lower")
        win_row.append(Cell(f"{won} of {total}", span=2))
    t.add_section([mean_row, win_row])
    t.notes += ctx.notes()
    return t


# ---------------------------------------------------------------------- horizon
def horizon_values(ctx: Context, split, key: str = "lpips") -> dict:
    """Cumulative and per-block means of baseline, method and their paired difference.

    Returns ``{"cumulative": [(0, b, base, method, diff)], "blocks": [(a, b, base, method, diff)]}``
    over the clips both models score, per-clip values averaged over runs.
    """
    spec = ctx.spec
    rows = ctx.scores.select(model=spec.method, split=split).rows
    if not rows:
        raise TableSkipped(f"no {spec.method} scores on {split}")
    full = int(rows[0]["frame_stop"] - rows[0]["frame_start"])
    horizons = sorted({int(c.split("_w")[1].split("_")[0]) for c in ctx.scores.columns
                       if c.startswith(f"{key}_w") and ctx.scores.has(c)} | {full})
    cum = {}
    for h in horizons:
        k = key if h == full else f"{key}_w{h}"
        a = ctx.per_clip(k, spec.baseline, split)
        b = ctx.per_clip(k, spec.method, split)
        _, va, vb = stats.paired(a, b)
        cum[h] = (float(va.mean()), float(vb.mean())) if len(va) else (np.nan, np.nan)
    base_blocks = block_means({h: v[0] for h, v in cum.items()})
    meth_blocks = block_means({h: v[1] for h, v in cum.items()})
    return {
        "cumulative": [(0, h, b, m, m - b) for h, (b, m) in cum.items()],
        "blocks": [(a, b, vb, vm, vm - vb) for (a, b, vb), (_, _, vm) in zip(base_blocks, meth_blocks)],
    }


def horizon_table(ctx: Context, key: str = "lpips") -> Table:
    """tab:curve:app: the metric over cumulative windows and per block of predicted frames."""
    spec = ctx.spec
    ctx.need(spec.method, spec.baseline)
    if not ctx.has(key):
        raise TableSkipped(f"no {key} column")
    values = {s: horizon_values(ctx, s, key) for s in ctx.runsplits}
    first = int(ctx.scores.select(model=spec.method).rows[0]["frame_start"])
    d = METRICS[key].digits
    n_cols = 1 + 3 * len(values)
    t = Table("tab:curve", f"{ctx.header(key, arrow=False)} as a function of the scored window, and per frame "
              "within each block of predicted frames (block means by differencing cumulative means), "
              "averaged over runs.", ["Predicted frames scored"] + ["control", spec.label(spec.method),
                                                                    "difference"] * len(values),
              [(ctx.runsplits[s], 3) for s in values])
    for part, title in (("cumulative", "Cumulative window, mean over the frames scored"),
                        ("blocks", "Mean per frame within each block")):
        rows = [[Cell(title, span=n_cols)]]
        entries = list(zip(*[values[s][part] for s in values]))
        for per_split in entries:
            a, b = per_split[0][:2]
            label = frames_label(a, b, first) + (f" {chunk_label(a, b)}" if part == "blocks" else "")
            row = [Cell(label)]
            for _, _, vb, vm, dv in per_split:
                cells = [Cell(fmt(vb, d)), Cell(fmt(vm, d))]
                bold_best(cells, [vb, vm], METRICS[key].better == "lower")
                row += cells + [Cell(fmt(dv, d, signed=True))]
            rows.append(row)
        t.add_section(rows)
    t.notes += ctx.notes()
    return t

"""Figures from score files: the horizon curves and the six-metric radar chart (PNG, Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never a display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .horizon import frames_label  # noqa: E402
from .tables import METRICS, Context, horizon_values  # noqa: E402
from .tables_quality import radar_values  # noqa: E402


def horizon_figure(ctx: Context, path: str | Path, key: str = "lpips") -> Path:
    """(a) the metric over cumulative windows, (b) per block; one line per model and split."""
    spec = ctx.spec
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.4))
    styles = ["-", "--", ":", "-."]
    first = int(ctx.scores.select(model=spec.method).rows[0]["frame_start"])
    for i, (split, label) in enumerate(ctx.runsplits.items()):
        v = horizon_values(ctx, split, key)
        ls = styles[i % len(styles)]
        cum_x = [b for _, b, *_ in v["cumulative"]]
        axes[0].plot(cum_x, [r[2] for r in v["cumulative"]], ls, marker="o", color="tab:gray",
                     label=f"{spec.label(spec.baseline)}, {label}")
        axes[0].plot(cum_x, [r[3] for r in v["cumulative"]], ls, marker="o", color="tab:red",
                     label=f"{spec.label(spec.method)}, {label}")
        centres = np.arange(len(v["blocks"]))
        w = 0.38 / max(1, len(ctx.runsplits))
        off = (i - (len(ctx.runsplits) - 1) / 2) * 2 * w
        axes[1].bar(centres + off - w / 2, [r[2] for r in v["blocks"]], w, color="tab:gray",
                    alpha=1.0 - 0.35 * i, label=f"{spec.label(spec.baseline)}, {label}")
        axes[1].bar(centres + off + w / 2, [r[3] for r in v["blocks"]], w, color="tab:red",
                    alpha=1.0 - 0.35 * i, label=f"{spec.label(spec.method)}, {label}")
        axes[1].set_xticks(centres, [frames_label(a, b, first).replace("frames ", "") for a, b, *_ in v["blocks"]])
    name = ctx.header(key, arrow=False)
    axes[0].set(title="(a) cumulative scoring window", xlabel="predicted frames scored", ylabel=name)
    axes[1].set(title="(b) mean per frame within each block", xlabel="clip frames", ylabel=name)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    axes[1].set_ylim(0, axes[1].get_ylim()[1] * 1.4)  # head room for the legend above the bars
    axes[1].legend(fontsize=7, loc="upper left", ncol=2)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def radar_figure(ctx: Context, path: str | Path) -> Path:
    """Six-metric radar chart: each axis rescaled so the worst model sits at 0.2 and the best
    at 1 (lower-is-better metrics inverted); each axis label gives the best and worst raw value."""
    values = radar_values(ctx)
    models = list(values)
    metric_keys = [k for k in values[models[0]] if all(np.isfinite(values[m].get(k, np.nan)) for m in models)]
    if len(metric_keys) < 3:
        raise ValueError("the radar chart needs at least three metrics defined for every model")
    angles = np.linspace(0, 2 * np.pi, len(metric_keys), endpoint=False)
    fig, ax = plt.subplots(figsize=(6.4, 5.6), subplot_kw={"polar": True})
    scaled = {m: [] for m in models}
    for k in metric_keys:
        v = np.array([values[m][k] for m in models])
        lo_better = METRICS[k].better == "lower"
        good = -v if lo_better else v
        span = good.max() - good.min()
        s = 0.2 + 0.8 * (good - good.min()) / span if span > 0 else np.ones_like(good)
        for m, x in zip(models, s):
            scaled[m].append(x)
    for m in models:
        closed = np.r_[scaled[m], scaled[m][:1]]
        is_method = m == ctx.spec.method
        ax.plot(np.r_[angles, angles[:1]], closed, lw=2.2 if is_method else 1.2, label=ctx.spec.label(m),
                color="tab:red" if is_method else None)
        ax.fill(np.r_[angles, angles[:1]], closed, alpha=0.12 if is_method else 0.04)
    labels = []
    for k in metric_keys:
        v = [values[m][k] for m in models]
        best = min(v) if METRICS[k].better == "lower" else max(v)
        worst = max(v) if METRICS[k].better == "lower" else min(v)
        d = min(METRICS[k].digits, 3)
        head = ctx.header(k).replace(" (random backbone)", "\n(random backbone)")
        labels.append(f"{head}\nbest {best:.{d}f}, worst {worst:.{d}f}")
    ax.set_xticks(angles, labels, fontsize=7)
    ax.tick_params(axis="x", pad=20)
    ax.set_theta_offset(np.pi / 2)  # first metric (LPIPS) at the top
    ax.set_yticks([0.2, 0.6, 1.0], ["worst", "", "best"], fontsize=7)
    ax.set_ylim(0, 1.05)
    ax.set_rlabel_position(90)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=min(4, len(models)), fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=150, bbox_inches="tight")  # polar labels reach past the axes
    plt.close(fig)
    return path

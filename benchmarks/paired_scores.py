"""Two forecasts on the same clips, clip-paired: A - B per metric with its 95% bootstrap interval.

    python benchmarks/paired_scores.py A.json B.json [--names touch vision]
    python benchmarks/paired_scores.py full.json motion.json --k-tolerance 3   # two online runs

A and B are per-clip score files of ``default_vs_trivial.py --json`` (each row holds the
"model" scores of one clip) or of ``online_vs_trivial.py --json``. Only the clips both files
score are compared: offline by clip id; online, where two runs of the node predict from nearly
but not always the same camera frames, ``--k-tolerance N`` pairs each prediction of A with the
unused prediction of B on the same episode whose t_K is nearest, at most N frames away (the
future both score then overlaps by at least 36 - N of its 36 frames). For example the motion
layer's touch ablation: the default, and the same checkpoint with ``tactile_scale`` 0.

Several runs pool when A and B (and ``--strata``) are comma-separated lists of the same length,
the i-th of each from the same held-out corpus (a seed): each file's clip ids are prefixed with
``<i>/``, so rows pair only within their own run and an episode of one seed is not another's::

    python benchmarks/paired_scores.py full_s4.json,full_s5.json notouch_s4.json,notouch_s5.json \
        --k-tolerance 3 --episodes --strata s4.csv,s5.csv --stratum touch_relevant
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from default_vs_trivial import METRICS, comparison, summarise  # noqa: E402


def episode_k(clip_id: str) -> tuple[str, int]:
    """``"episode3@250"`` (an online row) -> ("episode3", 250)."""
    name, _, k = clip_id.rpartition("@")
    if not name or not k.isdigit():
        raise ValueError(f"clip id {clip_id!r} is not an online row's <episode>@<K>")
    return name, int(k)


def match_by_k(a_rows: list[dict], b_rows: list[dict], tolerance: int) -> list[tuple[dict, dict]]:
    """Online rows of A and B paired within an episode by nearest K (|K_A - K_B| <= ``tolerance``),
    each row of B used once; the closest pairs are taken first."""
    a_keys = [episode_k(r["clip_id"]) for r in a_rows]
    b_keys = [episode_k(r["clip_id"]) for r in b_rows]
    candidates = sorted((abs(ka - kb), i, j) for i, (ea, ka) in enumerate(a_keys)
                        for j, (eb, kb) in enumerate(b_keys) if ea == eb and abs(ka - kb) <= tolerance)
    used_a, used_b, pairs = set(), set(), []
    for _, i, j in candidates:
        if i not in used_a and j not in used_b:
            used_a.add(i)
            used_b.add(j)
            pairs.append((a_rows[i], b_rows[j]))
    return pairs


def paired(a_rows: list[dict], b_rows: list[dict], k_tolerance: int | None = None) -> dict[str, dict]:
    """The table of ``default_vs_trivial.comparison`` over ``pair_rows`` (its "model" column is
    A, "held" is B)."""
    return comparison(pair_rows(a_rows, b_rows, k_tolerance))


def clustered_ci(groups: list[list[float]], n_boot: int = 10_000, seed: int = 0) -> tuple[float, float, float]:
    """Mean over all values and the 95% interval from resampling whole groups with replacement."""
    rng = np.random.default_rng(seed)
    sums = np.array([np.sum(g) for g in groups])
    counts = np.array([len(g) for g in groups])
    pick = rng.integers(0, len(groups), (n_boot, len(groups)))
    boot = sums[pick].sum(1) / counts[pick].sum(1)
    return float(sums.sum() / counts.sum()), float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def clustered(rows: list[dict], n_boot: int = 10_000, seed: int = 0) -> dict[str, tuple[float, float, float, int]]:
    """Per metric: mean A - B and its 95 % interval from resampling whole episodes (the part of
    the clip id before "@"), and the number of episodes. An episode's predictions share its
    scene and hands, so they are not independent draws."""
    out = {}
    for m in METRICS:
        groups: dict[str, list[float]] = {}
        for r in rows:
            d = float(r["model"][m]) - float(r["trivial"][m])
            if np.isfinite(d):
                groups.setdefault(r["clip_id"].rpartition("@")[0], []).append(d)
        out[m] = (*clustered_ci(list(groups.values()), n_boot, seed), len(groups))
    return out


def pooled(files: list[list[dict]]) -> list[dict]:
    """The rows of several runs as one list, each file's clip ids prefixed with ``<i>/`` (one
    file: unchanged)."""
    if len(files) == 1:
        return files[0]
    return [{**r, "clip_id": f"{i}/{r['clip_id']}"} for i, rows in enumerate(files) for r in rows]


def in_stratum(rows: list[dict], strata: Path, stratum: str) -> list[dict]:
    """The rows ``strata`` (a strata.csv) puts in ``stratum``; a row it does not list is an error
    naming the file, so a strata file of other clips is not taken for an empty stratum."""
    from dtwm_eval.strata import STRATA, read_strata

    if stratum not in STRATA:
        raise ValueError(f"--stratum must be one of {STRATA}, got {stratum!r}")
    table = read_strata(strata)
    missing = [r["clip_id"] for r in rows if r["clip_id"] not in table]
    if missing:
        raise ValueError(f"{strata}: no stratum for {len(missing)} row(s) of A, e.g. {missing[0]!r}")
    return [r for r in rows if table[r["clip_id"]] == stratum]


def pair_rows(a_rows: list[dict], b_rows: list[dict], k_tolerance: int | None = None) -> list[dict]:
    """Rows ``{"clip_id", "model": A's scores, "trivial": B's}`` for the shared clips. With
    ``k_tolerance`` the rows are online predictions paired by nearest t_K (``match_by_k``)."""
    if k_tolerance is None:
        b = {r["clip_id"]: r["model"] for r in b_rows}
        pairs = [(r, {"model": b[r["clip_id"]]}) for r in a_rows if r["clip_id"] in b]
    else:
        pairs = match_by_k(a_rows, b_rows, k_tolerance)
    rows = [{"clip_id": a["clip_id"], "model": a["model"], "trivial": b["model"]} for a, b in pairs]
    if not rows:
        raise ValueError("the two score files share no clip")
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("a", help="per-clip scores of forecast A (default_vs_trivial.py --json); "
                             "several runs: comma-separated")
    p.add_argument("b", help="per-clip scores of forecast B, as many files as A, in the same order")
    p.add_argument("--names", nargs=2, default=("A", "B"), help="labels of A and B")
    p.add_argument("--k-tolerance", type=int, default=None,
                   help="online rows: pair by nearest t_K within this many frames (default: exact clip ids)")
    p.add_argument("--episodes", action="store_true",
                   help="online rows: also give intervals from resampling whole episodes")
    p.add_argument("--strata", default=None,
                   help="strata.csv of A's rows (benchmarks/touch_strata.py), one per file of A: "
                        "compare within --stratum only")
    p.add_argument("--stratum", default="touch_relevant", help="the stratum --strata keeps")
    args = p.parse_args(argv)
    files = [args.a.split(","), args.b.split(",")]
    strata = args.strata.split(",") if args.strata is not None else None
    if len(files[0]) != len(files[1]) or (strata is not None and len(strata) != len(files[0])):
        p.error("A, B and --strata must list the same number of files")
    a_runs = [json.load(open(f)) for f in files[0]]
    if strata is not None:
        a_runs = [in_stratum(run, Path(f), args.stratum) for run, f in zip(a_runs, strata)]
    rows = [pooled(a_runs), pooled([json.load(open(f)) for f in files[1]])]
    pairs = pair_rows(*rows, k_tolerance=args.k_tolerance)
    table = comparison(pairs)
    n = max(r["n"] for r in table.values())  # a metric undefined on a clip counts fewer
    print(f"{n} pairs of {len(rows[0])} rows of A and {len(rows[1])} of B")
    head, *body = summarise(table).split("\n")
    a, b = args.names
    head = f"{'metric':<18}{a:>10}{b:>10}{a + ' - ' + b + ' [95% CI]':>32}  verdict"
    text = "\n".join([head, *body])
    print(f"{args.names[0]} ({args.a}) against {args.names[1]} ({args.b}), clip-paired")
    print(text.replace("HELD FRAME BETTER", f"{args.names[1].upper()} BETTER").replace(
        "model better", f"{args.names[0]} better"))
    if args.episodes:
        print("episode-clustered 95% intervals (whole episodes resampled, 10,000 times):")
        for m, (mean, lo, hi, n_ep) in clustered(pairs).items():
            print(f"  {m:<16}{mean:+10.3f} [{lo:+.3f}, {hi:+.3f}]  ({n_ep} episodes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Rescoring a saved ``benchmarks/slip_warning.py`` online run (its ``warnings.npz`` and
``events.json``) at other thresholds, and its per-episode table.

    .venv/bin/python benchmarks/slip_warning_points.py docs/results/slip_warning/online_seed53
    .venv/bin/python benchmarks/slip_warning_points.py docs/results/slip_warning/offline_seed47 \
        --offline-episodes 100 --seed 47

(an offline run saves no rows: ``--offline-episodes`` recomputes them, the world being a pure
function of its seed and the detector the bundled one).

The benchmark scores each detector at its operating threshold, chosen on the fit corpus. When
that threshold misses a target precision on the scored run, this says where the scored run's
own precision-recall curve reaches it: per event kind, 0.5 s and 1.0 s, and detector, the
lowest threshold whose alarms reach ``--precision`` (``slip_fit.operating_threshold``'s rule),
with the recall, the median lead of true alarms and the false alarms per minute there. That
threshold is chosen on the scored episodes themselves, so it is optimistic: it says what the
detector *can* do, not what the shipped threshold does. Writes ``points.md`` and
``per_episode.csv`` (per episode and hand: warnings, events, and for touch at the operating
threshold the slip / release events foreseen at 0.5 s and their leads) beside the run.

``--pool RUN ...`` scores the run together with other saved online runs at the same thresholds,
every episode of every run one bootstrap cluster, and writes ``pooled.md``: the figures a single
run of all those episodes would give (the benchmark's tables and its done criteria).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import slip_warning as bench  # noqa: E402

from dtwm_data.slip_fit import operating_threshold  # noqa: E402
from dtwm_data.slip_warning import OUTPUTS, TOUCH, VISION, WARN_HORIZONS_S  # noqa: E402


def load_run(folder: Path) -> tuple[bench.Warnings, dict, dict]:
    """The scored rows, the events and the summary of a saved online run."""
    try:
        z = np.load(folder / "warnings.npz")
        raw = json.loads((folder / "events.json").read_text())
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f"slip_warning_points: {folder}: {exc}") from None
    scores = {k[len("score_"):]: z[k] for k in z.files if k.startswith("score_")}
    w = bench.Warnings(z["episode"].astype(object), z["hand"], z["t"], z["in_contact"].astype(bool), scores)
    events = {(str(e), int(h)): [(float(t), s) for t, s in ev] for e, h, ev in raw}
    return w, events, summary


def pool_runs(folders: list[Path]) -> tuple[bench.Warnings, dict, dict]:
    """The rows and events of saved online runs as one run: episode ids become ``folder/episode``
    (each run numbers its bags from 0). All runs must share their thresholds."""
    parts, events, thresholds = [], {}, None
    for folder in folders:
        w, ev, summary = load_run(folder)
        if thresholds is None:
            thresholds = summary["thresholds"]
        elif summary["thresholds"] != thresholds:
            raise SystemExit(f"slip_warning_points: {folder}: its thresholds differ from "
                             f"{folders[0]}'s; runs are pooled only at the same thresholds")
        tag = np.array([f"{folder}/{e}" for e in w.episode], dtype=object)
        parts.append(dataclasses.replace(w, episode=tag))
        events.update({(f"{folder}/{e}", h): v for (e, h), v in ev.items()})
    return bench._concat(parts), events, thresholds


def pooled_report(folders: list[Path], n_boot: int) -> str:
    w, events, thresholds = pool_runs(folders)
    figs = bench.score_warnings(w, events, thresholds, n_boot=n_boot)
    done = bench.done_criteria(figs)
    return (f"Pooled: {', '.join(f'`{f}`' for f in folders)} at their thresholds, episodes as "
            f"clusters ({n_boot} bootstrap draws).\n\n" + bench.report({"subsets": {"all": figs}})
            + "\n" + "\n".join(f"- {k}: {'met' if v else 'NOT met'}" for k, v in done.items()) + "\n")


def point(w: bench.Warnings, events: dict, kind: str, h: float, det: str, thr: float) -> dict:
    """Precision, recall, median lead and false alarms per minute at threshold ``thr``."""
    y = bench.event_labels(w, events, kind, h)
    score = np.nan_to_num(w.scores[det][:, bench.output_column(kind, h)], nan=-1.0)
    alarm = score >= thr
    _, lead = bench.event_leads(w, events, kind, h, alarm)
    minutes = sum(bench.scored_minutes(w).values())
    tp, fp = int((alarm & (y > 0.5)).sum()), int((alarm & (y < 0.5)).sum())
    found = lead[np.isfinite(lead)]
    return {"threshold": thr, "precision": tp / max(tp + fp, 1), "recall": tp / max(int(y.sum()), 1),
            "median_lead_s": float(np.median(found)) if found.size else float("nan"),
            "events": int(lead.size), "foreseen": int(found.size),
            "false_alarms_per_min": int(bench.false_alarm_starts(w, alarm, y).sum()) / minutes}


def points_table(w, events, thresholds: dict, target: float) -> str:
    lines = [f"| event | horizon | detector | operating threshold: precision / recall / median lead | "
             f"lowest threshold reaching precision {target} on this run | precision / recall | "
             "median lead s | events foreseen | false alarms / min |", "|---|---|---|---|---|---|---|---|---|"]
    for kind in bench.KINDS:
        for h in WARN_HORIZONS_S:
            y = bench.event_labels(w, events, kind, h)
            for det in (TOUCH, VISION):
                col = bench.output_column(kind, h)
                op = point(w, events, kind, h, det, thresholds[det][OUTPUTS[col]])
                score = np.nan_to_num(w.scores[det][:, col], nan=-1.0)
                thr, info = operating_threshold(score, y > 0.5, target)
                reached = info["rule"].startswith("lowest")
                p = point(w, events, kind, h, det, thr) if reached else None
                head = (f"| {kind} | {h} s | {det} | {op['threshold']:.3f}: {op['precision']:.3f} / "
                        f"{op['recall']:.3f} / {op['median_lead_s']:.2f} s | ")
                lines.append(head + (f"{thr:.3f} | {p['precision']:.3f} / {p['recall']:.3f} | "
                                     f"{p['median_lead_s']:.2f} | {p['foreseen']} of {p['events']} | "
                                     f"{p['false_alarms_per_min']:.2f} |" if p else "not reached | | | | |"))
    return "\n".join(lines) + "\n"


def write_per_episode(path: Path, w, events, thresholds: dict) -> None:
    """Per episode and hand: warnings, events, touch's foreseen events and leads (0.5 s)."""
    with path.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["episode", "hand", "warnings", "slips", "releases", "slip_foreseen_0.5s",
                      "slip_leads_s", "release_foreseen_0.5s", "release_leads_s"])
        for key in sorted(set(zip(w.episode.tolist(), w.hand.tolist())), key=str):
            sub = w.subset((w.episode == key[0]) & (w.hand == key[1]))
            ev = events.get(key, [])
            row = [key[0], key[1], len(sub.t), sum(bool(s) for _, s in ev), len(ev)]
            for kind in bench.KINDS:
                col = bench.output_column(kind, 0.5)
                alarm = np.nan_to_num(sub.scores[TOUCH][:, col], nan=-1.0) >= thresholds[TOUCH][OUTPUTS[col]]
                _, lead = bench.event_leads(sub, events, kind, 0.5, alarm)
                row += [f"{int(np.isfinite(lead).sum())} of {lead.size}",
                        " ".join("-" if not np.isfinite(v) else f"{v:.2f}" for v in lead)]
            out.writerow(row)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path, help="the --out folder of an online slip_warning run")
    p.add_argument("--precision", type=float, default=0.8, help="target precision")
    p.add_argument("--offline-episodes", type=int, default=0,
                   help="recompute the rows of an offline run of this many episodes (bundled detector)")
    p.add_argument("--seed", type=int, default=1, help="with --offline-episodes: the corpus seed")
    p.add_argument("--stride", type=int, default=3, help="with --offline-episodes: frames between windows")
    p.add_argument("--bundled-thresholds", action="store_true",
                   help="an online run: score it at the bundled detector's thresholds, not the run's own "
                        "(a run scored before the thresholds were refitted); writes points_bundled.md")
    p.add_argument("--pool", type=Path, nargs="+", default=None, metavar="RUN",
                   help="other saved online runs to score with this one as one run; writes pooled.md")
    p.add_argument("--n-boot", type=int, default=2000, help="with --pool: bootstrap draws")
    args = p.parse_args(argv)
    if args.pool:
        text = pooled_report([args.run, *args.pool], args.n_boot)
        print(text)
        (args.run / "pooled.md").write_text(text)
        print(f"wrote {args.run / 'pooled.md'}")
        return 0
    if args.offline_episodes:
        from dtwm_data.synth import SynthConfig

        models = bench.load_models("")
        w, events = bench.offline_rows(SynthConfig(episodes=args.offline_episodes, seed=args.seed, video=False),
                                       models, args.stride)
        thresholds = {d: models[d].thresholds for d in (TOUCH, VISION)}
        args.run.mkdir(parents=True, exist_ok=True)
    else:
        w, events, summary = load_run(args.run)
        thresholds = summary["thresholds"]
        if args.bundled_thresholds:
            models = bench.load_models("")
            thresholds = {d: models[d].thresholds for d in (TOUCH, VISION)}
    text = (f"Rescored `{args.run}` ({len(w.t)} hand-warnings)"
            + (" at the bundled detector's thresholds" if args.bundled_thresholds else "")
            + "; the second threshold is chosen on these episodes (optimistic).\n\n"
            + points_table(w, events, thresholds, args.precision))
    print(text)
    if args.bundled_thresholds:  # the run's own tables stay as they were scored
        (args.run / "points_bundled.md").write_text(text)
        print(f"wrote {args.run / 'points_bundled.md'}")
        return 0
    (args.run / "points.md").write_text(text)
    write_per_episode(args.run / "per_episode.csv", w, events, thresholds)
    print(f"wrote {args.run / 'points.md'} and per_episode.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())

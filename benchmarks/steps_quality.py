"""Quality against denoising steps: teacher at 1/2/4/8/30 steps, distilled student at 1/2/4.

    python benchmarks/steps_quality.py --checkpoint runs/distilled --out docs/results/steps_quality
    python benchmarks/steps_quality.py --checkpoint runs/distilled --teacher-steps 1 2 --student-steps 1 --max-clips 2

Every row is measured in one run, on the same held-out clips (``default_vs_trivial``'s held-out
set: a fresh synthetic corpus, seed 1, which neither the default nor its student trained on),
predicting frames 13..48 from frames 0..12 at the clips' 320 x 432 exactly as
``default_vs_trivial.py`` does (its ``predict_frames`` and ``score``), with the same noise seed
for every row. Per row:

* against the held frame's future (the ground truth): PSNR, SSIM, hand-silhouette IoU and the
  hand-position error measured in crops centred on the frame-K position (``hand_px_kcrop``);
* against the teacher's 30-step output on the same clip and noise (how close a few-step
  setting comes to the reference sampler): the same four;
* seconds per prediction (wall, this process, one prediction at a time).

Intervals are clip-paired 95% bootstraps (``dtwm_eval.stats``) of each row minus the best row on
that metric. **The choice**: the fastest row whose four ground-truth metrics are each within the
interval of the best row's (the interval of the difference includes 0 or favours the row); it is
printed, and written with the table (``table.md``, ``summary.json``, ``per_clip.csv``).
``--paper`` adds the paper's sampler (30 steps, guidance 6) as a row.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from default_vs_trivial import add_held_out_args, held_out_clips, predict_frames, score  # noqa: E402

from dtwm_data import keys  # noqa: E402

METRICS = ("psnr", "ssim", "hand_iou", "hand_px_kcrop")
LOWER = {"hand_px_kcrop"}
REFERENCE_STEPS = 30


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_held_out_args(p)
    p.add_argument("--teacher-steps", type=int, nargs="+", default=[1, 2, 4, 8, 30])
    p.add_argument("--student-steps", type=int, nargs="+", default=[1, 2, 4])
    p.add_argument("--reference-steps", type=int, default=REFERENCE_STEPS,
                   help="teacher steps of the reference row the 'vs teacher' columns compare with")
    p.add_argument("--paper", action="store_true", help="add the paper's 30-step CFG-6 sampler as a row")
    p.add_argument("--work", type=Path, default=None, help="corpus / clip folder (default: temporary)")
    p.add_argument("--out", type=Path, default=None, help="write table.md, summary.json, per_clip.csv here")
    p.add_argument("--records", type=Path, default=None,
                   help="append each clip's scores here as it is measured (JSON lines), and skip the "
                        "clips already in it: a run cut short keeps what it measured")
    p.add_argument("--table-only", action="store_true",
                   help="measure nothing: build the table from --records")
    return p.parse_args(argv)


def reference_row(steps: int = REFERENCE_STEPS) -> str:
    return f"teacher-{steps}"


def settings(predictor, teacher_steps, student_steps, paper: bool,
             reference_steps: int = REFERENCE_STEPS) -> dict[str, dict]:
    """Row name -> ``Predictor.configure`` arguments (guidance: the checkpoint's for the teacher)."""
    g = predictor.cfg.sampler.guidance_scale
    rows = {f"teacher-{n}": {"weights": "teacher", "num_inference_steps": n, "guidance_scale": g}
            for n in teacher_steps}
    if reference_row(reference_steps) not in rows:
        rows[reference_row(reference_steps)] = {"weights": "teacher", "num_inference_steps": reference_steps,
                                                "guidance_scale": g}
    if paper:
        rows["paper-30-cfg6"] = {"weights": "teacher", "num_inference_steps": 30, "guidance_scale": 6.0}
    if predictor.student_meta is not None:
        rows.update({f"student-{n}": {"weights": "student", "num_inference_steps": n, "guidance_scale": g}
                     for n in student_steps})
    elif student_steps:
        print("note: the checkpoint has no student (student.safetensors): student rows left out", flush=True)
    return rows


def measure(predictor, store, rows: dict[str, dict], max_clips: int, reference: str,
            records: Path | None = None) -> list[dict]:
    """Per clip and row: seconds, scores against the truth and against the ``reference`` row;
    with ``records``, clips already there are read back instead, new ones appended."""
    import torch

    k = keys.OBSERVED_K
    out = read_records(records)
    done = {r["clip_id"] for r in out}
    for clip_id in store.clip_ids[:max_clips]:
        if clip_id in done:
            continue
        s = store.load(clip_id)
        gt = np.asarray(s.video[k + 1:])
        cen, ok, last, last_ok = s.centroids[k + 1:], s.centroid_valid[k + 1:], s.centroids[k], s.centroid_valid[k]
        preds, seconds = {}, {}
        for name, setting in rows.items():
            predictor.configure(**setting, seed=0)
            torch.manual_seed(0)
            t0 = time.perf_counter()
            preds[name] = predict_frames(predictor, s, k, gt.shape[1:3])
            seconds[name] = time.perf_counter() - t0
        ref = preds[reference]
        for name in rows:
            out.append({"clip_id": clip_id, "row": name, "seconds": seconds[name],
                        "truth": score(preds[name], gt, cen, ok, last, last_ok),
                        "teacher30": score(preds[name], ref, cen, ok, last, last_ok)})
        if records is not None:
            with records.open("a") as f:
                f.writelines(json.dumps(r) + "\n" for r in out[-len(rows):])
        print(f"{clip_id}: " + ", ".join(f"{n} {r['truth']['psnr']:.2f} dB {r['seconds']:.2f} s"
                                        for n, r in ((r["row"], r) for r in out[-len(rows):])), flush=True)
    return out


def read_records(path: Path | None) -> list[dict]:
    if path is None or not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _by_clip(records, row: str, against: str, metric: str) -> dict[str, float]:
    return {r["clip_id"]: float(r[against][metric]) for r in records if r["row"] == row}


def table(records: list[dict], rows: list[str], reference: str) -> dict[str, dict]:
    """Per row: means, each ground-truth metric's paired difference to the best row, seconds."""
    from dtwm_eval.stats import paired_difference

    out = {r: {"seconds": float(np.mean([x["seconds"] for x in records if x["row"] == r]))} for r in rows}
    for m in METRICS:
        means = {r: float(np.nanmean(list(_by_clip(records, r, "truth", m).values()))) for r in rows}
        best = (min if m in LOWER else max)(rows, key=lambda r: means[r])
        for r in rows:
            ci = paired_difference(_by_clip(records, r, "truth", m), _by_clip(records, best, "truth", m))
            worse = (ci.low > 0) if m in LOWER else (ci.high < 0)
            vs_t = _by_clip(records, r, "teacher30", m)
            out[r][m] = {"mean": means[r], "best": best, "diff": ci.mean, "low": ci.low, "high": ci.high,
                         "n": ci.n, "within_best": r == best or not worse,
                         "vs_teacher30": float(np.nanmean([v for v in vs_t.values() if np.isfinite(v)]))
                         if r != reference else None}
    return out


def choose(tab: dict[str, dict]) -> str:
    """The fastest row within the best's interval on all four ground-truth metrics."""
    ok = [r for r, v in tab.items() if all(v[m]["within_best"] for m in METRICS)]
    return min(ok or tab, key=lambda r: tab[r]["seconds"])


def markdown(tab: dict[str, dict], chosen: str) -> str:
    head = ("| row | s / prediction | " + " | ".join(
        f"{m} (row - best [95% CI])" for m in METRICS) + " | " +
        " | ".join(f"{m} vs teacher-30" for m in METRICS) + " |")
    lines = [head, "|" + "---|" * (2 + 2 * len(METRICS))]
    for r, v in tab.items():
        cells = []
        for m in METRICS:
            c = v[m]
            mark = "" if c["within_best"] else " (worse)"
            cells.append(f"{c['mean']:.3f}: {c['diff']:+.3f} [{c['low']:+.3f}, {c['high']:+.3f}]{mark}")
        ref = ["reference" if v[m]["vs_teacher30"] is None else f"{v[m]['vs_teacher30']:.3f}" for m in METRICS]
        name = f"**{r}** (chosen)" if r == chosen else r
        lines.append(f"| {name} | {v['seconds']:.3f} | " + " | ".join(cells) + " | " + " | ".join(ref) + " |")
    return "\n".join(lines)


def write(out: Path, records: list[dict], tab: dict, chosen: str, meta: dict) -> None:
    import csv

    out.mkdir(parents=True, exist_ok=True)
    with (out / "per_clip.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["clip_id", "row", "seconds"] + [f"{m}_{a}" for a in ("truth", "teacher30") for m in METRICS])
        for r in records:
            w.writerow([r["clip_id"], r["row"], f"{r['seconds']:.4f}"] +
                       [f"{r[a][m]:.6g}" for a in ("truth", "teacher30") for m in METRICS])
    (out / "summary.json").write_text(json.dumps({**meta, "chosen": chosen, "table": tab}, indent=1) + "\n")
    (out / "table.md").write_text(markdown(tab, chosen) + "\n")


def main(argv=None) -> int:
    from dtwm_model.inference.predictor import Predictor

    args = parse_args(argv)
    predictor = Predictor.from_checkpoint(args.checkpoint)
    rows = settings(predictor, args.teacher_steps, args.student_steps, args.paper, args.reference_steps)
    reference = reference_row(args.reference_steps)
    if args.table_only:
        records = read_records(args.records)
    else:
        with tempfile.TemporaryDirectory(prefix="dtwm_steps_") as tmp:
            store = held_out_clips(args.work or Path(tmp), args.episodes, args.seed)
            print(f"{len(store)} held-out clips (synthetic seed {args.seed}); scoring "
                  f"{min(len(store), args.max_clips)} with rows {', '.join(rows)}", flush=True)
            records = measure(predictor, store, rows, args.max_clips, reference, args.records)
    n = len({r["clip_id"] for r in records})
    tab = table(records, list(rows), reference)
    chosen = choose(tab)
    print(markdown(tab, chosen))
    print(f"fastest setting within the interval of the best on {', '.join(METRICS)}: {chosen}")
    if args.out:
        meta = {"checkpoint": str(args.checkpoint or "bundled"), "seed": args.seed, "episodes": args.episodes,
                "clips": n, "rows": rows, "student": predictor.student_meta and {
                    k: v for k, v in predictor.student_meta.items() if k != "losses"}}
        write(args.out, records, tab, chosen, meta)
        print(f"table, summary and per-clip scores -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

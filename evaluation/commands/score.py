"""``dtwm score --pred DIR --gt DIR --out FILE``: score predicted clips on disk.

Formats (see :mod:`dtwm_eval.io`): predictions are ``DIR/<clip_id>.npz`` (``frames``,
optional ``first_frame``) or ``.mp4``; the ground truth is a clip cache (a folder with
``manifest.json``; ``--split`` picks one of its split lists) or a folder of ``<clip_id>.npz``.
One CSV row per clip is appended to ``--out`` as soon as it is scored; rerunning skips the
clips already in the file (``--overwrite`` starts afresh). A clip that cannot be read or scored
is skipped and reported; the exit status is 1 when any was.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from ..io import CLIP_ERRORS, list_predictions, load_prediction, missing_predictions, open_ground_truth
from ..scores import ScoreTable, ScoreWriter
from ._common import add_scoring_args, build_scorer, print_summary, write_config


def configure_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pred", type=Path, required=True, help="folder of predicted clips (<clip_id>.npz / .mp4)")
    p.add_argument("--gt", type=Path, required=True, help="clip cache, or folder of ground-truth <clip_id>.npz")
    p.add_argument("--out", type=Path, required=True, help="score file to write (.csv), appended per clip")
    p.add_argument("--model", default=None, help="model name written to the rows (default: --pred's folder name)")
    p.add_argument("--run", default="1", help="run label of the rows (default 1)")
    p.add_argument("--split", default=None,
                   help="score the clips of this split of the clip cache (default: every predicted clip)")
    p.add_argument("--limit", type=int, default=None, help="score at most this many clips")
    p.add_argument("--overwrite", action="store_true", help="replace --out instead of resuming it")
    add_scoring_args(p)


def _clip_ids(args, gt) -> tuple[list[str], int]:
    if args.split is not None:
        wanted = gt.clip_ids(args.split)
        missing = missing_predictions(args.pred, wanted)
        if missing:
            print(f"warning: {len(missing)} clip(s) of split {args.split!r} have no prediction under "
                  f"{args.pred} (first: {missing[0]}); they are not scored", file=sys.stderr)
        return [c for c in wanted if c not in set(missing)], len(missing)
    return list_predictions(args.pred), 0


def run(args) -> int:
    scorer = build_scorer(args)
    gt = open_ground_truth(args.gt)
    ids, n_missing = _clip_ids(args, gt)
    model = args.model or args.pred.resolve().name
    split = args.split or "all"
    if args.overwrite and args.out.exists():
        args.out.unlink()
    done = ScoreTable.read([args.out]).scored() if args.out.is_file() else set()
    todo = [c for c in ids if (c, split, model, args.run) not in done]
    if args.limit is not None:
        todo = todo[: args.limit]
    if len(todo) < len(ids):
        print(f"{len(ids) - len(todo)} clip(s) already in {args.out} or beyond --limit; scoring {len(todo)}")
    rows, failed = [], {}
    with ScoreWriter(args.out, scorer.columns) as writer:
        for cid in tqdm(todo, desc=f"score {model}", unit="clip"):
            try:
                row = {**scorer.meta(cid, split, model, args.run),
                       **scorer.score(load_prediction(args.pred, cid), gt.load(cid))}
            except CLIP_ERRORS as e:  # one bad clip: report it and go on
                failed[cid] = f"{type(e).__name__}: {e}"
                continue
            writer.write(row)
            rows.append(row)
    write_config(args.out.with_suffix(".config.json"), scorer,
                 {"pred": str(args.pred), "gt": str(args.gt), "model": model, "run": args.run, "split": split})
    print_summary(rows, failed, args.out)
    if n_missing:
        print(f"{n_missing} clip(s) of the split had no prediction")
    return 1 if failed else 0

"""``dtwm tables --scores FILES --out DIR``: the paper's tables and figures from score files.

Writes, per table group, ``<group>.md`` and ``<group>.tex`` (comparison with clip-paired
differences, tactile_input, main_runs, per_run, horizon, hand_behaviour with the radar table,
sanity with the photometric probe and sharpness), ``tables.md`` with all of them, and
``horizon.png`` and ``radar.png``. Which model is the method and which the baseline, display
labels and split roles come from ``--spec`` (JSON fields of ``dtwm_eval.tables.TableSpec``)
and the flags below; tables whose inputs are missing are skipped with the reason.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from ..report import write_report
from ..scores import ScoreTable
from ..tables import TableSpec


def _pair(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    a, b = text.split("=", 1)
    return a.strip(), b.strip()


def configure_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scores", type=Path, nargs="+", required=True, help="score files (.csv; .parquet with pyarrow)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--spec", type=Path, default=None, help="JSON table spec (TableSpec fields)")
    p.add_argument("--method", default=None, help="model name of the method (default dtwm)")
    p.add_argument("--baseline", default=None, help="model name of the vision-only baseline (default vision_only)")
    p.add_argument("--others", nargs="*", default=None, help="other visual-tactile models, in row order")
    p.add_argument("--label", type=_pair, action="append", default=[], metavar="MODEL=LABEL",
                   help="display label of a model; repeatable")
    p.add_argument("--compare-split", type=_pair, action="append", default=[], metavar="SPLIT=LABEL",
                   help="split of the comparison tables and its column label (default: session_heldout_id=ID, "
                        "session_heldout_ood=OOD); repeatable")
    p.add_argument("--run-split", type=_pair, action="append", default=[], metavar="SPLIT=LABEL",
                   help="split of the run and horizon tables (default: heldout_episodes, training_episodes)")
    p.add_argument("--clips", type=Path, default=None,
                   help="clip cache whose split lists define table splits missing from the scores "
                        "(e.g. the ID/OOD tiers of a scored session_heldout)")
    p.add_argument("--split-list", type=_pair, action="append", default=[], metavar="SPLIT=FILE",
                   help="a plain clip list (one id per line) that defines a table split missing from "
                        "the scores, e.g. a stratum written by dtwm_eval.strata; repeatable")
    p.add_argument("--no-figures", action="store_true", help="tables only")


def spec_from_args(args) -> TableSpec:
    spec = TableSpec.load(args.spec) if args.spec else TableSpec()
    changes = {}
    if args.method:
        changes["method"] = args.method
        changes["reconstruction"] = f"{args.method}_reconstruction"
    if args.baseline:
        changes["baseline"] = args.baseline
    if args.others is not None:
        changes["others"] = tuple(args.others)
    if args.label:
        changes["labels"] = {**spec.labels, **dict(args.label)}
    if args.compare_split:
        changes["compare_splits"] = dict(args.compare_split)
    if args.run_split:
        changes["run_splits"] = dict(args.run_split)
    return dataclasses.replace(spec, **changes) if changes else spec


def _split_lists(clips: Path, names: list[str]) -> dict[str, list[str]]:
    from dtwm_data.splits import read_split

    lists = {}
    for name in names:
        try:
            lists[name] = read_split(clips, name)
        except FileNotFoundError as e:
            print(f"note: {e}", file=sys.stderr)
    return lists


def run(args) -> int:
    scores = ScoreTable.read(args.scores)
    if not len(scores):
        print(f"error: no score rows in {[str(p) for p in args.scores]}", file=sys.stderr)
        return 2
    spec = spec_from_args(args)
    if args.clips is not None:
        scores = scores.with_splits(_split_lists(args.clips, [*spec.compare_splits, *spec.run_splits]))
    if args.split_list:
        lists = {}
        for name, file in args.split_list:
            if not Path(file).is_file():
                print(f"error: --split-list {name}={file}: no such file", file=sys.stderr)
                return 2
            lists[name] = Path(file).read_text().split()
        scores = scores.with_splits(lists)
    report = write_report(scores, spec, args.out, figures=not args.no_figures)
    print(f"{len(scores)} rows; models {scores.models()}; splits {scores.splits()}")
    for p in report.written:
        print(f"wrote {p}")
    for name, why in report.skipped.items():
        print(f"skipped {name}: {why}")
    return 0

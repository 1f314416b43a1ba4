"""``python -m dtwm_eval.commands.power --scores FILES --effect-rel 0.05``: held-out clips and
seeds a DTWM - control comparison needs, from a pilot's per-clip score files.

The formula and the variance model are in :mod:`dtwm_eval.power`. The effect is an input: the
size the touch oracle (``benchmarks/touch_oracle.py``) predicts, absolute (``--effect``, metric
units) or relative to the control's mean (``--effect-rel``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dtwm_data.commands import standalone_main

from ..power import estimate, report
from ..scores import ScoreTable

DEFAULT_METRICS = ("hand_track_px", "hand_iou", "release_timing_agree", "hand_centroid_px", "lpips")


def configure_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scores", type=Path, nargs="+", required=True, help="per-clip score files of the pilot")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--effect", type=float, help="effect to resolve, in metric units")
    g.add_argument("--effect-rel", type=float, help="effect to resolve, as a share of the control's mean")
    p.add_argument("--metrics", nargs="+", default=list(DEFAULT_METRICS),
                   help=f"score columns (default {' '.join(DEFAULT_METRICS)}; absent ones are skipped)")
    p.add_argument("--seeds", type=int, default=5, help="seeds per model in the planned run (default 5)")
    p.add_argument("--a", default="dtwm", help="model A (default dtwm)")
    p.add_argument("--b", default="control", help="model B (default control)")
    p.add_argument("--split", default=None, help="split of the rows (default: all)")


def run(args) -> int:
    if args.seeds < 1:
        print("error: --seeds must be >= 1", file=sys.stderr)
        return 2
    table = ScoreTable.read(args.scores)
    relative = args.effect is None
    effect = args.effect_rel if relative else args.effect
    lines = [f"# Power: {args.a} − {args.b}, planned {args.seeds} seeds per model", ""]
    for m in args.metrics:
        try:
            lines += report(estimate(table, m, args.a, args.b, args.split), (effect,), args.seeds, relative)
        except ValueError as e:
            lines.append(f"- `{m}`: skipped ({e})")
    print("\n".join(lines))
    return 0


def main(argv: list[str] | None = None) -> int:
    return standalone_main("python -m dtwm_eval.commands.power", __doc__, configure_parser, run, argv)


if __name__ == "__main__":
    sys.exit(main())

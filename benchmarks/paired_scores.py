"""Two forecasts on the same clips, clip-paired: A - B per metric with its 95% bootstrap interval.

    python benchmarks/paired_scores.py A.json B.json [--names touch vision]

A and B are per-clip score files of ``default_vs_trivial.py --json`` (each row holds the
"model" scores of one clip). Only the clips both files score are compared. For the motion
layer's touch ablation (issue #10): the bundled default, and the same checkpoint with a hand
head trained by ``dtwm train-motion --no-touch``, on the same held-out clips.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from default_vs_trivial import comparison, summarise  # noqa: E402


def paired(a_rows: list[dict], b_rows: list[dict]) -> dict[str, dict]:
    """Rows ``{"clip_id", "model": A's scores, "trivial": B's}`` for the shared clips -> the table
    of ``default_vs_trivial.comparison`` (its "model" column is A, "held" is B)."""
    b = {r["clip_id"]: r["model"] for r in b_rows}
    rows = [{"clip_id": r["clip_id"], "model": r["model"], "trivial": b[r["clip_id"]]}
            for r in a_rows if r["clip_id"] in b]
    if not rows:
        raise ValueError("the two score files share no clip")
    return comparison(rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("a", help="per-clip scores of forecast A (default_vs_trivial.py --json)")
    p.add_argument("b", help="per-clip scores of forecast B")
    p.add_argument("--names", nargs=2, default=("A", "B"), help="labels of A and B")
    args = p.parse_args(argv)
    rows = [json.load(open(f)) for f in (args.a, args.b)]
    table = paired(*rows)
    head, *body = summarise(table).split("\n")
    a, b = args.names
    head = f"{'metric':<18}{a:>10}{b:>10}{a + ' - ' + b + ' [95% CI]':>32}  verdict"
    text = "\n".join([head, *body])
    print(f"{args.names[0]} ({args.a}) against {args.names[1]} ({args.b}), clip-paired")
    print(text.replace("HELD FRAME BETTER", f"{args.names[1].upper()} BETTER").replace(
        "model better", f"{args.names[0]} better"))
    return 0


if __name__ == "__main__":
    sys.exit(main())

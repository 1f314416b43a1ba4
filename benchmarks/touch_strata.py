"""The touch-relevant stratum of scored windows: which offline clips or online predictions had a
release or slip within their predicted frames.

    python benchmarks/touch_strata.py scores.json --seed 4 --episodes 10 --out strata.csv
    python benchmarks/touch_strata.py online.json --seed 4 --episodes 6 --frames 400 --online --out s.csv
    python benchmarks/paired_scores.py full.json notouch.json --strata strata.csv --stratum touch_relevant

The scores are a ``default_vs_trivial.py --json`` or ``online_vs_trivial.py --json`` file. The
benchmark's held-out corpus is made again from its seed (``--seed``, ``--episodes``, and for the
online benchmark ``--frames``), without video: the glove streams are a function of the seed and
the episode's index alone. Each row's window is the 49 frames from K - 12 to K + 36: an offline
clip starts at 49 x its index (``Scene/task/episode/NNN``), an online row names its episode and K
(``episode<i>@<K>``). The stratum is ``dtwm_eval.strata.pressure_strata``'s, from the recorded
pressure alone, as on the real corpus.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paired_scores import episode_k  # noqa: E402

from dtwm_data import keys  # noqa: E402


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scores", type=Path, help="per-clip scores (default_vs_trivial.py / online_vs_trivial.py --json)")
    p.add_argument("--seed", type=int, required=True, help="the benchmark's corpus seed")
    p.add_argument("--episodes", type=int, required=True, help="the benchmark's episodes")
    p.add_argument("--frames", type=int, default=None,
                   help="frames per episode (online_vs_trivial.py's --frames; offline: the corpus default)")
    p.add_argument("--online", action="store_true", help="rows are online predictions (<episode>@<K>)")
    p.add_argument("--out", type=Path, required=True, help="strata.csv to write")
    return p.parse_args(argv)


def corpus_pressure(seed: int, episodes: int, frames: int | None) -> tuple[list[str], list[np.ndarray]]:
    """Episode ids (``Scene/task/folder``, chronological) and their (T, 2, 21, 21) pressure."""
    from dtwm_data.episode import read_episode
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    extra = {} if frames is None else {"frames": (frames, frames)}
    with tempfile.TemporaryDirectory() as tmp:
        paths = synthesize_corpus(Path(tmp) / "corpus", config=SynthConfig(
            episodes=episodes, seed=seed, video=False, **extra))
        eps = [read_episode(p, check_video=False, load_raw=False, require_video=False) for p in paths]
    return [e.episode_id for e in eps], [np.nan_to_num(e.pressure) for e in eps]


def window_of(clip_id: str, online: bool, ids: list[str]) -> tuple[int, int]:
    """(episode index, first frame) of a row's 49-frame window; ValueError names the row."""
    if online:
        name, k = episode_k(clip_id)
        if not name.startswith("episode") or not name[7:].isdigit():
            raise ValueError(f"row {clip_id!r} is not an online row's episode<i>@<K>")
        return int(name[7:]), k - keys.OBSERVED_K
    episode, _, index = clip_id.rpartition("/")
    if episode not in ids or not index.isdigit():
        raise ValueError(f"row {clip_id!r}: no episode {episode!r} in the corpus made from this seed")
    return ids.index(episode), int(index) * keys.CLIP_FRAMES


def strata(rows: list[dict], ids: list[str], pressure: list[np.ndarray], online: bool) -> dict[str, dict]:
    from dtwm_eval.strata import pressure_strata

    out = {}
    for r in rows:
        e, start = window_of(r["clip_id"], online, ids)
        if e >= len(pressure) or start < 0 or start + keys.CLIP_FRAMES > len(pressure[e]):
            raise ValueError(f"row {r['clip_id']!r}: frames {start}..{start + keys.CLIP_FRAMES - 1} "
                             f"are outside the corpus made from this seed")
        out[r["clip_id"]] = pressure_strata(pressure[e][start:start + keys.CLIP_FRAMES])
    return out


def main(argv=None) -> int:
    from dtwm_eval.strata import STRATA, write_strata

    args = parse_args(argv)
    rows = json.loads(args.scores.read_text())
    ids, pressure = corpus_pressure(args.seed, args.episodes, args.frames)
    table = strata(rows, ids, pressure, args.online)
    write_strata(args.out, table)
    counts = {s: sum(r["stratum"] == s for r in table.values()) for s in STRATA}
    print(f"{args.out}: {len(table)} rows, " + ", ".join(f"{s} {n}" for s, n in counts.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())

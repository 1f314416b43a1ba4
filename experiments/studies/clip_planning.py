"""Clip-planning throughput: clips written per second by ``build_clip_cache`` (read episode,
gap-fill joints, decode + resize video, render skeletons, centroids, regions, write mp4 + npz).

    python experiments/studies/clip_planning.py --corpus DIR [--workers N]
    python experiments/studies/clip_planning.py --synth 20          # generate a synthetic corpus first

Prints the measured clips/s (and per-episode seconds) for the given number of workers.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--corpus", type=Path, help="corpus root (default: synthesise one)")
    parser.add_argument("--synth", type=int, default=20, help="episodes to synthesise without --corpus")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--limit", type=int, default=None, help="first N episodes only")
    args = parser.parse_args()

    from dtwm_data.clips import build_clip_cache
    from dtwm_data.episode import find_episodes

    with tempfile.TemporaryDirectory() as tmp:
        corpus = args.corpus
        if corpus is None:
            from dtwm_data.synth import synthesize_corpus

            corpus = Path(tmp) / "corpus"
            t0 = time.perf_counter()
            synthesize_corpus(corpus, args.synth, 0)
            print(f"synthesised {args.synth} episodes in {time.perf_counter() - t0:.1f} s")
        paths = find_episodes(corpus)[: args.limit]
        rep = build_clip_cache(corpus, Path(tmp) / "cache", episodes=paths, workers=args.workers,
                               progress=False)
        print(f"{rep.written_clips} clips from {rep.num_episodes} episodes ({len(rep.skipped)} skipped) "
              f"in {rep.seconds:.2f} s with {args.workers} worker(s): "
              f"{rep.clips_per_second:.2f} clips/s, {rep.seconds / max(1, rep.num_episodes):.2f} s/episode")


if __name__ == "__main__":
    main()

"""A checkpoint's codec round trip against the held frame, on held-out clips at the model resolution.

    python benchmarks/codec_vs_held.py                          # bundled codec, 6 unseen episodes
    python benchmarks/codec_vs_held.py --checkpoint runs/tiny --episodes 10

The codec is the ceiling of any model decoded through it: if encoding and decoding the true
future cannot beat "hold frame K", no forecast can. Held-out clips come from a fresh synthetic
corpus (seed 1; the bundled default trains on seed 0). Frames are resized to the checkpoint's
resolution the way the input builder resizes them; the round trip encodes and decodes the whole
49-frame clip; both are scored on frames K+1..48 (PSNR: mean over frames, SSIM as in
``dtwm_eval``). Prints means, the clip-paired margin round trip - held with its 95% bootstrap
interval (``dtwm_eval.stats``), and the worst clip's margin.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from dtwm_data import keys

try:
    from benchmarks.default_vs_trivial import add_held_out_args, held_out_clips
except ImportError:  # run as a script (python benchmarks/codec_vs_held.py)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from default_vs_trivial import add_held_out_args, held_out_clips


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_held_out_args(p)
    p.add_argument("--work", type=Path, default=None, help="corpus / clip folder (default: temporary)")
    return p.parse_args(argv)


def summarise(rows: list[dict]) -> str:
    from dtwm_eval.stats import mean_difference_ci

    lines = [f"{'metric':<6}{'round trip':>12}{'held frame':>12}{'margin [95% CI]':>30}{'worst clip':>12}"]
    for m in ("psnr", "ssim"):
        a = np.array([r[f"round_trip_{m}"] for r in rows])
        b = np.array([r[f"held_{m}"] for r in rows])
        ci = mean_difference_ci(a - b)
        lines.append(f"{m:<6}{a.mean():>12.3f}{b.mean():>12.3f}"
                     f"{f'{ci.mean:+.3f} [{ci.low:+.3f}, {ci.high:+.3f}]':>30}{(a - b).min():>+12.3f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    from dtwm_model import checkpoint as ckpt
    from dtwm_model.checkpoint import bundled_checkpoint
    from dtwm_model.network.codec import build_codec
    from dtwm_model.training.heldout import codec_round_trip

    args = parse_args(argv)
    path = args.checkpoint or bundled_checkpoint()
    cfg = ckpt.read_config(path)
    codec = build_codec(cfg.codec, state=ckpt.read_codec_state(path))
    with tempfile.TemporaryDirectory(prefix="dtwm_codec_") as tmp:
        store = held_out_clips(args.work or Path(tmp), args.episodes, args.seed)
        ids = store.clip_ids[: args.max_clips]
        rows = [codec_round_trip(codec, store.load(c), (cfg.height, cfg.width)) for c in ids]
    c = cfg.codec
    print(f"codec {c.kind} z={c.z_dim} block={c.spatial_factor} whiten={c.pca_whiten} at "
          f"{cfg.height}x{cfg.width}; {len(rows)} held-out clips (seed {args.seed}), frames "
          f"{keys.OBSERVED_K + 1}..{keys.CLIP_FRAMES - 1}")
    print(summarise(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())

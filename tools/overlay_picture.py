"""Render the README's overlay picture from the ImageMarker messages the predictor published.

    python tools/overlay_picture.py --out docs/overlay.png

Runs the ``make demo`` graph (synthetic episode -> bag -> replay -> predictor with the bundled
model -> recorder), then, for one recorded prediction, draws the markers received on
``dtwm/predicted_frames/overlay`` onto the predicted frames they are stamped with, and those of
``dtwm/camera_overlay`` onto the observed camera frame at t_K: a strip of the camera at t_K and
predicted frames 1, 12, 24, 36. Nothing is re-computed here: only received messages are drawn.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np


def _camera_frame(episode: Path, t_k_ns: int) -> np.ndarray:
    from dtwm_data.episode import read_episode

    ep = read_episode(episode)
    k = int(np.argmin(np.abs(np.round(ep.ts * 1e9).astype(np.int64) - t_k_ns)))
    return ep.read_frames(k, k + 1)[0]


def main(argv=None) -> int:
    import cv2

    from dtwm_msg_adapters.overlay import draw_markers
    from dtwm_ros.demo import _make_bag, _run_graph, parse_args

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("docs/overlay.png"))
    ap.add_argument("--steps", type=int, default=30)
    opts = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        episode, bag = _make_bag(Path(tmp), 150, 11)
        done, _ = _run_graph(bag, parse_args(["--steps", str(opts.steps)]))
        rec = next((r for r in done if r.overlays and r.camera_overlay), None)
        if rec is None:
            print("no prediction with overlay markers was recorded", file=sys.stderr)
            return 1
        stamps = sorted(rec.frames)
        h, w = rec.frames[stamps[0]].shape[:2]
        cam = _camera_frame(episode, rec.t_k_ns)
        panels = [cv2.resize(draw_markers(cam, rec.camera_overlay), (w * 2, h * 2))]
        for i in (0, 11, 23, 35):
            frame = draw_markers(rec.frames[stamps[i]], rec.overlays.get(stamps[i], []))
            panels.append(cv2.resize(frame, (w * 2, h * 2), interpolation=cv2.INTER_NEAREST))
    strip = np.concatenate(panels, axis=1)
    opts.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(opts.out), strip[..., ::-1])
    n = sum(len(v) for v in rec.overlays.values()) + len(rec.camera_overlay)
    print(f"wrote {opts.out} from {n} ImageMarker messages of the prediction at "
          f"t_K={rec.t_k_ns / 1e9:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

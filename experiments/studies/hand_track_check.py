"""How well the dark-glove tracker follows the real hand: tracked ground truth against the
ground-truth skeleton centroids, for the node's tracker settings and the evaluation's.

    python experiments/studies/hand_track_check.py --clips CLIP_CACHE --split session_heldout
    python experiments/studies/hand_track_check.py --clips CLIP_CACHE --ids-from SCORES.csv  # a dtwm eval's clips

For every clip the tracker starts at the skeleton centroid of frame K = 12 and follows the
ground-truth frames 13-48 (``dtwm_eval.hand_tracks.held_track``). Printed per setting: the
median and 90th percentile over hands of each hand's median distance to the skeleton centroid
(px at the stored 320 x 432), and the median correlation of the two displacements from frame K.
The metrics of ``dtwm_eval.hand_tracks`` compare two tracks, so a tracker that drifts off the
glove makes them noise, whatever the model does.
"""

from __future__ import annotations

import argparse
import csv
import sys

import numpy as np

SETTINGS = {"node (crop 0.25, dark < 60)": (0.25, 60.0), "dark < 64, crop 0.25": (0.25, 64.0),
            "evaluation (crop 0.15, dark < 40)": (0.15, 40.0)}


def hand_errors(clips, crop_frac: float, threshold: float, k: int = 12) -> tuple[list, list]:
    from dtwm_eval.config import TrackMetricConfig
    from dtwm_eval.hand_tracks import held_track

    cfg = TrackMetricConfig(crop_frac=crop_frac, dark_threshold=threshold)
    errors, corr = [], []
    for g in clips:
        frames = g.frames[k + 1:]
        scale = np.array(frames.shape[1:3], dtype=np.float64)
        track = held_track(frames, g.centroids[k], g.centroid_valid[k], cfg)
        for hand in np.flatnonzero(g.centroid_valid[k]):
            ok = g.centroid_valid[k + 1:, hand]
            if ok.sum() < 3:
                continue
            skel, origin = g.centroids[k + 1:, hand] * scale, g.centroids[k, hand] * scale
            errors.append(float(np.median(np.linalg.norm(track[ok, hand] - skel[ok], axis=-1))))
            a = np.linalg.norm(track[ok, hand] - origin, axis=-1)
            b = np.linalg.norm(skel[ok] - origin, axis=-1)
            if a.std() > 0 and b.std() > 0:
                corr.append(float(np.corrcoef(a, b)[0, 1]))
    return errors, corr


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--clips", required=True, help="clip cache")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--split", help="split list of the cache")
    g.add_argument("--ids-from", help="a per-clip score CSV whose clip ids to use")
    a = p.parse_args(argv)
    from dtwm_eval.io import open_ground_truth

    gt = open_ground_truth(a.clips)
    ids = gt.clip_ids(a.split) if a.split else sorted({r["clip_id"] for r in csv.DictReader(open(a.ids_from))})
    clips = [gt.load(c) for c in ids]
    print(f"{len(clips)} clips of {a.clips}\n")
    print("| tracker setting | hands | median px | p90 px | displacement corr. |\n| --- | --- | --- | --- | --- |")
    for name, (frac, thr) in SETTINGS.items():
        err, corr = hand_errors(clips, frac, thr)
        print(f"| {name} | {len(err)} | {np.median(err):.1f} | {np.percentile(err, 90):.1f} | "
              f"{np.median(corr):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

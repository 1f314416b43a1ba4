"""Upper bound of a rigid per-hand forecast: frame K with each hand's dark silhouette (inside a
box around its K centroid) translated by a displacement; the vacated pixels filled from the
earliest observed frame in which they were not dark. Displacement: 'true' (ground-truth
centroid track, the ceiling), 'zero' (the rigid machinery with no motion: ~ the held frame),
'velocity' (constant velocity of frames K-4..K, observed only: a vision-only forecast)."""
import sys, json
import numpy as np
sys.path.insert(0, "/work/main/benchmarks")
from default_vs_trivial import score, comparison, summarise
from dtwm_data.clips import ClipStore
from dtwm_eval.config import HandMetricConfig

thr = HandMetricConfig().dark_threshold
store = ClipStore("/tmp/pilot/eval/clips")
k, box = 12, 60


def background(video, k):
    """Per pixel the latest observed frame <= K where it was not dark, else frame K."""
    bg = video[k].copy()
    filled = ~(video[k].mean(-1) < thr)
    for f in range(k - 1, -1, -1):
        ok = ~filled & ~(video[f].mean(-1) < thr)
        bg[ok] = video[f][ok]
        filled |= ok
    return bg


def rigid(video, cen, ok, mode, given=None):
    H, W = video.shape[1:3]
    fk = video[k]
    bg = background(video, k)
    dark = fk.mean(-1) < thr
    masks = []
    for h in range(2):
        m = np.zeros((H, W), bool)
        if ok[k, h]:
            cy, cx = cen[k, h, 0] * H, cen[k, h, 1] * W
            y0, y1 = int(max(0, cy - box)), int(min(H, cy + box)); x0, x1 = int(max(0, cx - box)), int(min(W, cx + box))
            m[y0:y1, x0:x1] = dark[y0:y1, x0:x1]
        masks.append(m)
    out = []
    for t in range(k + 1, video.shape[0]):
        frame = fk.copy()
        for h in range(2):
            if masks[h].any():
                frame[masks[h]] = bg[masks[h]]
        for h in range(2):
            if not masks[h].any():
                continue
            d = (0, 0)
            if mode == "true" and ok[t, h] and ok[k, h]:
                d = (int(round((cen[t, h, 0] - cen[k, h, 0]) * H)), int(round((cen[t, h, 1] - cen[k, h, 1]) * W)))
            if mode == "given":
                d = (int(round(given[t - k - 1, h, 0] * H)), int(round(given[t - k - 1, h, 1] * W)))
            if mode == "velocity" and ok[k, h] and ok[k - 4, h]:
                vel = (cen[k, h] - cen[k - 4, h]) / 4.0  # per frame, observed frames only
                d = (int(round(vel[0] * (t - k) * H)), int(round(vel[1] * (t - k) * W)))
            ys, xs = np.nonzero(masks[h])
            ny, nx = ys + d[0], xs + d[1]
            keep = (ny >= 0) & (ny < H) & (nx >= 0) & (nx < W)
            frame[ny[keep], nx[keep]] = fk[ys[keep], xs[keep]]
        out.append(frame)
    return np.stack(out)


for mode in (sys.argv[1:] or ("zero", "true", "velocity")) if __name__ == "__main__" else ():
    rows = []
    for cid in store.clip_ids[:24]:
        s = store.load(cid)
        v = np.asarray(s.video)
        gt = v[k + 1:]
        pred = rigid(v, s.centroids, s.centroid_valid, mode)
        held = np.repeat(v[k:k + 1], len(gt), 0)
        c, o = s.centroids[k + 1:], s.centroid_valid[k + 1:]
        rows.append({"clip_id": cid, "model": score(pred, gt, c, o, s.centroids[k], s.centroid_valid[k]),
                     "trivial": score(held, gt, c, o, s.centroids[k], s.centroid_valid[k])})
    print("== rigid displacement:", mode)
    print(summarise(comparison(rows)))
    json.dump(rows, open(f"/tmp/pilot/rigid_{mode}.json", "w"))

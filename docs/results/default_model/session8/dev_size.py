"""Scratch (seed 1 dev clips): the bundled default published at several sizes, both it and the
held frame at that size upsampled to 320x432 for scoring, as online_vs_trivial does."""
import sys, numpy as np, torch
sys.path.insert(0, "/work/main/benchmarks")
from default_vs_trivial import score, comparison
from dtwm_data.clips import ClipStore
from dtwm_data.clip_window import window_from_clip
from dtwm_eval.metrics import resize_frames
from dtwm_model.inputs import frames_to_tensor, to_uint8
from dtwm_model.predictor import Predictor
torch.set_num_threads(2)
p = Predictor.from_checkpoint(None)
ev = ClipStore("/tmp/pilot/eval/clips"); k = 12
sizes = [tuple(int(x) for x in a.split("x")) for a in sys.argv[1:]] or [(96, 128), (192, 256), (240, 320)]
rows = {hw: [] for hw in sizes}
for cid in ev.clip_ids[:24]:
    s = ev.load(cid); v = np.asarray(s.video); w = window_from_clip(s, k)
    gt = v[k + 1:]; full = v.shape[1:3]
    c, o = s.centroids[k + 1:], s.centroid_valid[k + 1:]
    for hw in sizes:
        pred = p.predict(w, k, out_hw=hw).frames
        held = to_uint8(frames_to_tensor(v[k][None], hw))
        pu = resize_frames(pred, full); hu = np.repeat(resize_frames(held, full), len(gt), 0)
        rows[hw].append({"clip_id": cid, "model": score(pu, gt, c, o, s.centroids[k], s.centroid_valid[k]),
                         "trivial": score(hu, gt, c, o, s.centroids[k], s.centroid_valid[k])})
for hw in sizes:
    t = comparison(rows[hw])
    print(f"{hw}", "  ".join(f"{m} {t[m]['margin']:+.4f} [{t[m]['low']:+.4f},{t[m]['high']:+.4f}]" for m in ("psnr", "ssim", "hand_iou", "hand_px_kcrop")), flush=True)

"""Scratch: dev (seed 1, 24 clips) variants of the motion layer at the node's 96x128, upsampled
to the clips' 320x432 for scoring as benchmarks/online_vs_trivial.py does."""
import sys, copy, dataclasses, numpy as np, torch
sys.path.insert(0, "/work/main/benchmarks")
from default_vs_trivial import score, comparison
from dtwm_data.clips import ClipStore
from dtwm_data.clip_window import window_from_clip
from dtwm_eval.metrics import resize_frames
from dtwm_model.inputs import frames_to_tensor, to_uint8
from dtwm_model.predictor import Predictor
p = Predictor.from_checkpoint(None)
ev = ClipStore("/tmp/pilot/eval/clips"); k = 12
cache = []
for cid in ev.clip_ids[:24]:
    s = ev.load(cid); v = np.asarray(s.video); w = window_from_clip(s, k)
    p.use_motion = False
    mf = p.predict(w, k).frames
    cache.append((cid, s, v, w, torch.from_numpy(mf).float().div(127.5).sub(1).permute(3, 0, 1, 2)))
p.use_motion = True
base = p.motion_layer
def run(name, **kw):
    layer = copy.deepcopy(base)
    layer.cfg = dataclasses.replace(layer.cfg, **kw); layer.hands.cfg = layer.cfg
    p.motion_layer = layer
    rows = []
    for cid, s, v, w, mf in cache:
        out = p.motion_frames(w, k, mf)
        pred = ((out.permute(1, 2, 3, 0) + 1) * 127.5).round().clamp(0, 255).byte().numpy()
        gt = v[k + 1:]; hw = v.shape[1:3]
        held = to_uint8(frames_to_tensor(v[k][None], tuple(mf.shape[-2:])))
        pred_up = resize_frames(pred, hw); held_up = np.repeat(resize_frames(held, hw), len(gt), 0)
        c, o = s.centroids[k + 1:], s.centroid_valid[k + 1:]
        rows.append({"clip_id": cid, "model": score(pred_up, gt, c, o, s.centroids[k], s.centroid_valid[k]),
                     "trivial": score(held_up, gt, c, o, s.centroids[k], s.centroid_valid[k])})
    t = comparison(rows)
    print(f"{name:22s}", "  ".join(f"{m} {t[m]['margin']:+.4f} [{t[m]['low']:+.4f},{t[m]['high']:+.4f}]" for m in ("psnr", "ssim", "hand_iou", "hand_px_kcrop")), flush=True)
V = {"bundled": {}, "blend0.3": {"model_blend": 0.3}, "blend0": {"model_blend": 0.0}, "blur0": {"camera_blur": 0.0},
     "blend0.3_blur0": {"model_blend": 0.3, "camera_blur": 0.0}, "blur1": {"camera_blur": 1.0}}
with torch.no_grad():
    for n in (sys.argv[1:] or V):
        run(n, **V[n])

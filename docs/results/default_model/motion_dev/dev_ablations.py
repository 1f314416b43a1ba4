"""Dev-set (seed 1, 24 clips) ablations of the motion layer; transformer frames computed once."""
import sys, json, dataclasses, copy
import numpy as np, torch
sys.path.insert(0, "/work/main/benchmarks")
from default_vs_trivial import score, comparison, summarise
from dtwm_data.clips import ClipStore
from dtwm_data.clip_window import window_from_clip
from dtwm_model.predictor import Predictor
p = Predictor.from_checkpoint(None)
ev = ClipStore("/tmp/pilot/eval/clips"); k = 12
cache = []
for cid in ev.clip_ids[:24]:
    s = ev.load(cid); v = np.asarray(s.video)
    w = window_from_clip(s, k)
    p.use_motion = False
    mf = p.predict(w, k, out_hw=v.shape[1:3]).frames
    cache.append((cid, s, v, w, torch.from_numpy(mf).float().div(127.5).sub(1).permute(3, 0, 1, 2)))
base_layer = p.motion_layer
def run(name, **cfgkw):
    layer = copy.deepcopy(base_layer)
    layer.cfg = dataclasses.replace(layer.cfg, **{k2: v2 for k2, v2 in cfgkw.items() if k2 in {f.name for f in dataclasses.fields(layer.cfg)}})
    layer.hands.cfg = layer.cfg
    if cfgkw.get("no_camera"): layer.camera.weight.zero_(); layer.camera.spread.zero_()
    if cfgkw.get("no_hands"): layer.hands.net[-1].weight.data.zero_(); layer.hands.net[-1].bias.data.zero_()
    if "hand_gain" in cfgkw: layer.hands.net[-1].weight.data *= cfgkw["hand_gain"]; layer.hands.net[-1].bias.data *= cfgkw["hand_gain"]
    p.motion_layer = layer
    rows = []
    for cid, s, v, w, mf in cache:
        out = p.motion_frames(w, k, mf)
        pred = ((out.permute(1, 2, 3, 0) + 1) * 127.5).round().clamp(0, 255).byte().numpy()
        gt = v[k + 1:]; held = np.repeat(v[k:k + 1], len(gt), 0)
        c, o = s.centroids[k + 1:], s.centroid_valid[k + 1:]
        rows.append({"clip_id": cid, "model": score(pred, gt, c, o, s.centroids[k], s.centroid_valid[k]),
                     "trivial": score(held, gt, c, o, s.centroids[k], s.centroid_valid[k])})
    t = comparison(rows)
    print(f"{name:28s}", "  ".join(f"{m} {t[m]['margin']:+.3f} [{t[m]['low']:+.3f},{t[m]['high']:+.3f}]" for m in ("psnr", "ssim", "hand_iou", "hand_px_kcrop")), flush=True)
    return rows
variants = {
  "default": {}, "blend0": {"model_blend": 0.0}, "blend0.3": {"model_blend": 0.3}, "no_camera": {"no_camera": True},
  "no_hands": {"no_hands": True}, "b03_blur1": {"model_blend": 0.3, "camera_blur": 1.0},
  "b05_blur1.5": {"camera_blur": 1.5}, "b03_blur1.5": {"model_blend": 0.3, "camera_blur": 1.5}, "b07_blur1": {"model_blend": 0.7, "camera_blur": 1.0}, "blur1": {"camera_blur": 1.0}, "blur0": {"camera_blur": 0.0}, "hand_gain0.7": {"hand_gain": 0.7},
}
for name in (sys.argv[1:] or variants):
    run(name, **variants[name])

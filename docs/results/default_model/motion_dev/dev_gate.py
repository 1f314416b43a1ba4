"""Scratch: dev (seed 1, 24 clips) ablation of a confidence gate on the hand moves."""
import sys, copy, numpy as np, torch
sys.path.insert(0, "/work/main/benchmarks")
from default_vs_trivial import score, comparison
from dtwm_data.clips import ClipStore
from dtwm_data.clip_window import window_from_clip
from dtwm_model.predictor import Predictor
p = Predictor.from_checkpoint(None)
ev = ClipStore("/tmp/pilot/eval/clips"); k = 12
cache = []
for cid in ev.clip_ids[:24]:
    s = ev.load(cid); v = np.asarray(s.video); w = window_from_clip(s, k)
    p.use_motion = False
    mf = p.predict(w, k, out_hw=v.shape[1:3]).frames
    cache.append((cid, s, v, w, torch.from_numpy(mf).float().div(127.5).sub(1).permute(3, 0, 1, 2)))
p.use_motion = True
base = p.motion_layer
H = base.cfg.horizon
net = torch.nn.Sequential(torch.nn.Linear(base.num_features, 256), torch.nn.GELU(), torch.nn.Linear(256, 256), torch.nn.GELU(), torch.nn.Linear(256, H))
net.load_state_dict(torch.load("/tmp/gate/spread.pt"))
class Gated(torch.nn.Module):
    def __init__(self, head, lam, mode):
        super().__init__(); self.head, self.lam, self.mode = head, lam, mode
    def forward(self, x):
        mu = self.head(x)
        var = 2 * net((x - self.head.mean) / self.head.std).exp() / 100  # expected |r|^2, normalised
        m2 = (mu ** 2).sum(-1)
        if self.mode == "all":
            m2, var = m2.mean(-1, keepdim=True), var.mean(-1, keepdim=True)
        g = m2 / (m2 + self.lam * var + 1e-12)
        return mu * g[..., None]
def run(name, lam, mode="h"):
    layer = copy.deepcopy(base)
    if lam > 0: layer.hands = Gated(base.hands, lam, mode)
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
    print(f"{name:16s}", "  ".join(f"{m} {t[m]['margin']:+.3f} [{t[m]['low']:+.3f},{t[m]['high']:+.3f}]" for m in ("psnr", "ssim", "hand_iou", "hand_px_kcrop")), flush=True)
with torch.no_grad():
    for spec in sys.argv[1:]:
        mode, lam = spec.split(":")
        run(spec, float(lam), mode)

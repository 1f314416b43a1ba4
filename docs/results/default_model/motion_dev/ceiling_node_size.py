"""Scratch: the SSIM ceiling of a camera forecast at the node's 96x128 on the dev clips: frame K
shifted by the *true* global shift of each future frame (phase correlation against frame K),
at 96x128 and at 320x432, both scored at 320x432 against the held frame at the same size."""
import sys, numpy as np, torch
sys.path.insert(0, "/work/main/benchmarks")
from default_vs_trivial import score, comparison
from dtwm_data.clips import ClipStore
from dtwm_eval.metrics import resize_frames
from dtwm_model.inputs import frames_to_tensor, to_uint8
from dtwm_model.motion import grey, phase_shifts, shift_frames
ev = ClipStore("/tmp/pilot/eval/clips"); k = 12
for hw in ((96, 128), (320, 432)):
    rows = []
    for cid in ev.clip_ids[:24]:
        s = ev.load(cid); v = np.asarray(s.video); full = v.shape[1:3]
        vid = frames_to_tensor(v, hw)  # (3, T, H, W) in [-1, 1]
        shifts = phase_shifts(grey(vid), k, range(k + 1, v.shape[0]))
        ok = shifts.abs().amax(1) <= 0.03
        shifts = torch.where(ok[:, None], shifts, torch.zeros_like(shifts))
        out = shift_frames(vid[:, k], shifts)  # (T', 3, H, W)
        pred = ((out.permute(0, 2, 3, 1) + 1) * 127.5).round().clamp(0, 255).byte().numpy()
        held = to_uint8(frames_to_tensor(v[k][None], hw))
        gt = v[k + 1:]
        pu, hu = resize_frames(pred, full), np.repeat(resize_frames(held, full), len(gt), 0)
        c, o = s.centroids[k + 1:], s.centroid_valid[k + 1:]
        rows.append({"clip_id": cid, "model": score(pu, gt, c, o, s.centroids[k], s.centroid_valid[k]),
                     "trivial": score(hu, gt, c, o, s.centroids[k], s.centroid_valid[k])})
    t = comparison(rows)
    print(hw, "true camera shift:", "  ".join(f"{m} {t[m]['margin']:+.4f} [{t[m]['low']:+.4f},{t[m]['high']:+.4f}]" for m in ("psnr", "ssim")), flush=True)

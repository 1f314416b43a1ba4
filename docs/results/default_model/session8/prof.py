"""Scratch: predictor stage costs vs the size of the returned frames."""
import time, sys, numpy as np, torch, cv2
from dtwm_data.clips import ClipStore
from dtwm_data.clip_window import window_from_clip
from dtwm_model.predictor import Predictor
torch.set_num_threads(2)
p = Predictor.from_checkpoint(None)
ev = ClipStore("/tmp/pilot/eval/clips"); k = 12
s = ev.load(ev.clip_ids[0]); w = window_from_clip(s, k)
cam = np.stack([cv2.resize(f, (640, 480)) for f in np.asarray(w.frames)])
w.frames = cam
for hw in [None, (144, 192), (192, 256), (240, 320), (480, 640)]:
    ts = []
    for r in range(4):
        pr = p.predict(w, k, out_hw=hw)
        ts.append(pr.timings)
    med = {n: np.median([t[n] for t in ts[1:]]) * 1000 for n in ts[0]}
    print(hw, pr.frames.shape, " ".join(f"{n} {v:.0f}" for n, v in med.items()), flush=True)

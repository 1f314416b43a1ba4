"""Scratch: fit a spread net against the bundled hand head's mean (frozen)."""
import sys, time, torch, numpy as np
from pathlib import Path
from dtwm_model.motion_training import synthetic_motion_corpus, _split
from dtwm_data.motion_features import corpus_streams, hand_windows
from dtwm_model.motion import MotionLayer
root = Path("/tmp/gate/corpus")
if not root.exists():
    synthetic_motion_corpus(root, 600, 0)
t = time.time(); streams = corpus_streams(root); print("streams", time.time() - t, flush=True)
layer = MotionLayer.load("/work/main/model/default")
cfg = layer.cfg
tr, va = _split(len(streams), 0)
x, y, m = hand_windows([streams[i] for i in tr], cfg.history, cfg.horizon, cfg.touch)
xv, yv, mv = hand_windows([streams[i] for i in va], cfg.history, cfg.horizon, cfg.touch, stride=12)
x, y, m = map(torch.from_numpy, (x, y, m)); xv, yv, mv = map(torch.from_numpy, (xv, yv, mv))
head = layer.hands
with torch.no_grad():
    mu, muv = head(x), head(xv)
r2 = ((mu - y) ** 2).sum(-1) * 100; r2v = ((muv - yv) ** 2).sum(-1) * 100  # (N, H), x10 units squared
net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], 256), torch.nn.GELU(), torch.nn.Linear(256, 256), torch.nn.GELU(), torch.nn.Linear(256, cfg.horizon))
torch.nn.init.zeros_(net[-1].weight); torch.nn.init.zeros_(net[-1].bias)
torch.manual_seed(0)
opt = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=0.01); steps = 3000
sch = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
norm = lambda a: (a - head.mean) / head.std
mf = m.float(); mvf = mv.float()
for s in range(steps):
    idx = torch.randint(0, len(x), (512,))
    ls = net(norm(x[idx]))  # log variance per axis, x10 units
    nll = (ls + r2[idx] / (2 * ls.exp())) * mf[idx]
    loss = nll.sum() / mf[idx].sum()
    opt.zero_grad(); loss.backward(); opt.step(); sch.step()
    if s % 500 == 0: print(s, loss.item(), flush=True)
with torch.no_grad():
    lv = net(norm(xv))
    z = r2v / (2 * lv.exp())  # chi2_2 / 2 -> exp(1): P(z<1)=0.63
    print("heldout frac within:", float(((z < 1).float() * mvf).sum() / mvf.sum()), "(0.63 if calibrated)")
    print("heldout nll", float(((lv + r2v / (2 * lv.exp())) * mvf).sum() / mvf.sum()), "const", float(((r2v.mean().log()) + 1) ))
torch.save(net.state_dict(), "/tmp/gate/spread.pt")

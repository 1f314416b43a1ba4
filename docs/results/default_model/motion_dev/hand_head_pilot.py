"""Pilot: per-hand displacement MLP trained on sliding windows over many (video-free) synthetic
episodes; rigid composite on the 24 held-out seed-1 clips. usage: pilot.py prep N | train touch|vision | eval touch|vision"""
import sys, json, time, glob
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "/work/main/docs/results/default_model/pilots_session4")
sys.path.insert(0, "/work/main/benchmarks")
from dtwm_data import keys
from dtwm_data.channels import onhand_mask

HOR, HIST = 36, 13
ON = onhand_mask()
HW = (96, 128)


def centroids(joints, valid):
    from dtwm_data.skeleton import skeleton_centroids
    return skeleton_centroids(joints, valid, (keys.CAMERA_H, keys.CAMERA_W), HW)


def feats(cen, ok, joints, pressure, k, h, touch=True):
    sl = slice(k - HIST + 1, k + 1)
    c, v = cen[sl, h], ok[sl, h]
    rel = np.where(v[:, None], c - cen[k, h], 0.0)
    j = np.nan_to_num(joints[k, h] - joints[k, h, :1]).reshape(-1) * 10
    z = np.nan_to_num(joints[k, h, 0, 2:3])
    f = [rel.reshape(-1) * 10, v.astype(np.float32), j, z, cen[k, h], [float(h)]]
    if touch:
        p = np.nan_to_num(pressure[sl, h]).astype(np.float32)
        force = p[:, ON[h]].mean(1)
        area = (p[:, ON[h]] > 0.05).mean(1)
        f += [force * 5, area * 5, [force[-1] - force[-5], area[-1] - area[-5], force.max() * 5]]
    return np.concatenate([np.asarray(x, np.float32).reshape(-1) for x in f])


def prep(n, seed=2000):
    from dtwm_data.synth import synthesize_corpus
    from dtwm_data.episode import find_episodes, read_episode
    from dtwm_data.joints import fill_gaps
    root = Path(f"/tmp/mh/corpus_{n}")
    t = time.time()
    if not root.exists():
        from dtwm_data.synth import SynthConfig; synthesize_corpus(root, config=SynthConfig(episodes=n, seed=seed, video=False), overwrite=True)
    print("synth", time.time() - t)
    for d in find_episodes(root):
        (Path(d) / "chest.mp4").touch()
    out = []
    for p in find_episodes(root):
        ep = read_episode(p, check_video=False, load_raw=False)
        j, v = fill_gaps(ep.joints, ep.joints_valid, keys.MAX_INTERP_GAP)
        cen, ok = centroids(j, v)
        out.append(dict(cen=cen, ok=ok, joints=j.astype(np.float32), pressure=np.nan_to_num(ep.pressure).astype(np.float16)))
    np.save(f"/tmp/mh/eps_{n}.npy", out, allow_pickle=True)
    print("prep", time.time() - t, len(out))


def dataset(eps, touch, stride=3):
    X, Y, M = [], [], []
    for e in eps:
        T = len(e["cen"])
        for k in range(HIST - 1, T - 1, stride):
            for h in range(2):
                if not e["ok"][k, h]:
                    continue
                fut = np.arange(k + 1, k + 1 + HOR)
                m = fut < T
                fut = np.minimum(fut, T - 1)
                y = e["cen"][fut, h] - e["cen"][k, h]
                m = m & e["ok"][fut, h]
                X.append(feats(e["cen"], e["ok"], e["joints"], e["pressure"], k, h, touch))
                Y.append(np.where(m[:, None], y, 0)); M.append(m)
    return (torch.tensor(np.stack(X)), torch.tensor(np.stack(Y), dtype=torch.float32).reshape(len(X), -1),
            torch.tensor(np.stack(M), dtype=torch.float32).repeat_interleave(2, 1))


def train(X, Y, M, steps=4000, seed=0):
    torch.manual_seed(seed)
    mu, sd = X.mean(0), X.std(0) + 1e-3
    net = torch.nn.Sequential(torch.nn.Linear(X.shape[1], 256), torch.nn.GELU(), torch.nn.Linear(256, 256),
                              torch.nn.GELU(), torch.nn.Linear(256, Y.shape[1]))
    torch.nn.init.zeros_(net[-1].weight); torch.nn.init.zeros_(net[-1].bias)
    opt = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=0.01)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
    for i in range(steps):
        idx = torch.randint(0, len(X), (512,))
        pred = net((X[idx] - mu) / sd)
        loss = (((pred - Y[idx]) * 10) ** 2 * M[idx]).sum() / M[idx].sum()
        opt.zero_grad(); loss.backward(); opt.step(); sched.step()
        if i % 1000 == 0:
            print(i, float(loss))
    net.eval()
    return net, mu, sd


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "prep":
        prep(int(sys.argv[2]))
        sys.exit()
    touch = sys.argv[2] == "touch"
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 400
    eps = list(np.load(f"/tmp/mh/eps_{n}.npy", allow_pickle=True))
    ntr = int(len(eps) * 0.9)
    t = time.time()
    X, Y, M = dataset(eps[:ntr], touch)
    Xv, Yv, Mv = dataset(eps[ntr:], touch, stride=12)
    print("samples", len(X), len(Xv), "features", X.shape[1], time.time() - t)
    net, mu, sd = train(X, Y, M)
    with torch.no_grad():
        pv = net((Xv - mu) / sd)
    err = lambda p: float((((p - Yv) * 10) ** 2 * Mv).sum() / Mv.sum())
    print("val mse x100: zero", err(torch.zeros_like(Yv)), "model", err(pv))
    torch.save(dict(net=net.state_dict(), mu=mu, sd=sd, touch=touch, nin=X.shape[1]), f"/tmp/mh/net_{sys.argv[2]}.pt")
    # eval on the held-out clips with the rigid composite
    import rigid_ceiling as rc
    from default_vs_trivial import score, comparison, summarise
    from dtwm_data.clips import ClipStore
    ev = ClipStore("/tmp/pilot/eval/clips")
    k = 12
    rows = []
    for cid in ev.clip_ids[:24]:
        s = ev.load(cid)
        v = np.asarray(s.video)
        cen, ok = centroids(s.joints, s.joints_valid)
        disp = np.zeros((HOR, 2, 2), np.float32)
        for h in range(2):
            if ok[k, h]:
                with torch.no_grad():
                    x = torch.tensor(feats(cen, ok, s.joints, s.pressure, k, h, touch))[None]
                    disp[:, h] = net((x - mu) / sd).numpy().reshape(HOR, 2)
        pred = rc.rigid(v, s.centroids, s.centroid_valid, "given", disp)
        gt = v[k + 1:]
        held = np.repeat(v[k:k + 1], len(gt), 0)
        c, o = s.centroids[k + 1:], s.centroid_valid[k + 1:]
        rows.append({"clip_id": cid, "model": score(pred, gt, c, o, s.centroids[k], s.centroid_valid[k]),
                     "trivial": score(held, gt, c, o, s.centroids[k], s.centroid_valid[k])})
    print("== learned displacement,", "vision + touch" if touch else "vision only")
    print(summarise(comparison(rows)))
    json.dump(rows, open(f"/tmp/mh/eval_{sys.argv[2]}.json", "w"))

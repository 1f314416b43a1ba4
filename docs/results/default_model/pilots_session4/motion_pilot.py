"""Pilot: a small MLP predicts each hand's displacement over frames K+1..K+36 from observable
streams (centroid track, joints, glove pressure of frames 0..K), and the rigid composite of
rigid_ceiling.py moves the K silhouette by it. Trained on the default's corpus, scored on the
held-out seed-1 clips. usage: motion_pilot.py [touch|vision]"""
import sys, json
import numpy as np
import torch
sys.path.insert(0, "/tmp/pilot")
sys.path.insert(0, "/work/main/benchmarks")
from dtwm_data.clips import ClipStore

H = 36


def hand_features(s, k, h, touch=True):
    c, ok = s.centroids[: k + 1, h], s.centroid_valid[: k + 1, h]
    rel = np.where(ok[:, None], c - c[k], 0.0)[-9:]
    j = s.joints[k, h]
    jrel = np.nan_to_num((j - j[:1]).reshape(-1)) * 10
    jprev = s.joints[k - 4, h]
    jmove = np.nan_to_num((j[0] - jprev[0])) * 10
    f = [rel.reshape(-1) * 10, ok[-9:].astype(np.float32), jrel, jmove, c[k] if ok[k] else np.zeros(2), [float(h)]]
    if touch:
        p = s.pressure[: k + 1, h].astype(np.float32)[-9:]
        on = s.onhand[h]
        force = p[:, on].mean(1)
        area = (p[:, on] > 0.05).mean(1)
        f += [force * 5, area * 5, [force[-1] - force[-5], area[-1] - area[-5]]]
    return np.concatenate([np.asarray(x, np.float32).reshape(-1) for x in f])


def dataset(store, ks, touch):
    X, Y, M = [], [], []
    for cid in store.clip_ids:
        s = store.load(cid, video=False)
        for k in ks:
            for h in range(2):
                if not s.centroid_valid[k, h]:
                    continue
                fut = slice(k + 1, k + 1 + H)
                y = s.centroids[fut, h] - s.centroids[k, h]
                m = s.centroid_valid[fut, h]
                X.append(hand_features(s, k, h, touch)); Y.append(np.where(m[:, None], y, 0)); M.append(m)
    return (torch.tensor(np.stack(X)), torch.tensor(np.stack(Y), dtype=torch.float32).reshape(len(X), -1),
            torch.tensor(np.stack(M), dtype=torch.float32).repeat_interleave(2, 1))


def train(X, Y, M, steps=3000, seed=0):
    torch.manual_seed(seed)
    mu, sd = X.mean(0), X.std(0) + 1e-3
    net = torch.nn.Sequential(torch.nn.Linear(X.shape[1], 128), torch.nn.GELU(), torch.nn.Linear(128, 128),
                              torch.nn.GELU(), torch.nn.Linear(128, Y.shape[1]))
    torch.nn.init.zeros_(net[-1].weight); torch.nn.init.zeros_(net[-1].bias)
    opt = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=0.05)
    for i in range(steps):
        idx = torch.randint(0, len(X), (256,))
        pred = net((X[idx] - mu) / sd)
        loss = (torch.nn.functional.smooth_l1_loss(pred * 10, Y[idx] * 10, reduction="none") * M[idx]).sum() / M[idx].sum()
        opt.zero_grad(); loss.backward(); opt.step()
    net.eval()
    return lambda x: net((x - mu) / sd)


if __name__ == "__main__":
    touch = (sys.argv[1] if len(sys.argv) > 1 else "touch") == "touch"
    tr = ClipStore("/tmp/pilot/work/clips")
    X, Y, M = dataset(tr, (8, 12), touch)
    print("train samples", len(X), "features", X.shape[1])
    f = train(X, Y, M)
    import rigid_ceiling as rc
    from default_vs_trivial import score, comparison, summarise
    ev = ClipStore("/tmp/pilot/eval/clips")
    k = 12
    rows = []
    for cid in ev.clip_ids[:24]:
        s = ev.load(cid)
        v = np.asarray(s.video)
        disp = np.zeros((H, 2, 2), np.float32)
        for h in range(2):
            if s.centroid_valid[k, h]:
                with torch.no_grad():
                    disp[:, h] = f(torch.tensor(hand_features(s, k, h, touch))[None]).numpy().reshape(H, 2)
        pred = rc.rigid(v, s.centroids, s.centroid_valid, "given", disp)
        gt = v[k + 1:]
        held = np.repeat(v[k:k + 1], len(gt), 0)
        c, o = s.centroids[k + 1:], s.centroid_valid[k + 1:]
        rows.append({"clip_id": cid, "model": score(pred, gt, c, o, s.centroids[k], s.centroid_valid[k]),
                     "trivial": score(held, gt, c, o, s.centroids[k], s.centroid_valid[k])})
    print("== learned displacement,", "vision + touch" if touch else "vision only")
    print(summarise(comparison(rows)))
    json.dump(rows, open(f"/tmp/pilot/motion_{'touch' if touch else 'vision'}.json", "w"))

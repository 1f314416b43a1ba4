"""Can the transformer's tokens correct the hand head's forecast? A readout fitted on them.

    python -m experiments.transformer_hands.fit --train WORK/train_0.npz WORK/train_1.npz \
        --val WORK/val_0.npz --source tokens

``--source tokens``: the last block's video tokens (what the transformer computed);
``--source inputs``: the patch-embedded observed latents its first block reads (the ablation:
the same readout on the transformer's input, so a gain there is not the transformer's).
Prints the mean Euclidean error (px at 320 x 432) of each hand's displacement over the 36
predicted frames: held, the head's mean, its gated move, and the head's mean plus the readout's
correction, with a bootstrap interval over episodes of the paired difference.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

PX = np.array([320.0, 432.0], np.float32)  # normalised (y, x) -> px at the evaluation size


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--train", type=Path, nargs="+", required=True)
    p.add_argument("--val", type=Path, nargs="+", required=True)
    p.add_argument("--source", choices=("tokens", "inputs"), default="tokens")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--only-predicted", action="store_true",
                   help="read only the tokens of the predicted latent frames (what a cached, "
                        "multi-step sampler's last call computes)")
    p.add_argument("--save", type=Path, default=None)
    p.add_argument("--heads", type=int, default=4)
    p.add_argument("--width", type=int, default=32)
    p.add_argument("--hidden", type=int, default=256)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--weight-decay", type=float, default=0.05)
    return p.parse_args(argv)


def corpus_args(doc: str) -> argparse.ArgumentParser:
    """The arguments of a study that reads the episodes behind its feature files too."""
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    for split in ("train", "val"):
        p.add_argument(f"--{split}-corpus", type=Path, required=True, help=f"the {split} episodes")
        p.add_argument(f"--{split}", type=Path, nargs="+", required=True, help="their extract.py files")
    return p


TOKENS = ("tokens", "inputs")
"""extract.py's two token arrays: most of a file's bytes."""


def load(paths, source: str | None = None) -> dict[str, np.ndarray]:
    """The arrays of ``extract.py`` files, concatenated; of the token arrays only ``source``
    is read (None: neither)."""
    parts = []
    for p in paths:
        with np.load(p) as f:
            parts.append({k: f[k] for k in f.files if k not in TOKENS or k == source})
    out = {k: np.concatenate([d[k] for d in parts]) for k in parts[0] if k != "grid"}
    out["grid"] = parts[0]["grid"]
    return out


def samples(d: dict, source: str | None = None):
    """Per (window, hand) with the hand tracked at K: token index, hand, arrays (``x``: the
    ``source`` tokens of every window, when given)."""
    w, h = np.nonzero(d["hand_ok"])
    out = {"w": w, "h": h, "mean": d["mean"][w, h], "truth": d["truth"][w, h],
           "ok": d["truth_ok"][w, h], "cen": d["features"][w, h, :2], "episode": d["episode"][w]}
    if source is not None:
        out["x"] = d[source]
    return out


def token_positions(grid, num_tokens: int) -> torch.Tensor:
    """(S, 3) latent frame / (T-1), and token centre (y, x) normalised, row-major as the tokens."""
    n, gh, gw = (int(v) for v in grid)
    f, y, x = torch.meshgrid(torch.arange(n), torch.arange(gh), torch.arange(gw), indexing="ij")
    pos = torch.stack([f / max(n - 1, 1), (y + 0.5) / gh, (x + 0.5) / gw], -1).reshape(-1, 3)
    return pos[:num_tokens].float()


class HandReadout(torch.nn.Module):
    """Attention pooling of the tokens around each hand -> a correction (36, 2) of its move."""

    def __init__(self, dim: int, num_frames: int, heads: int = 4, width: int = 32, hidden: int = 256,
                 horizon: int = 36):
        super().__init__()
        self.heads, self.width, self.horizon = heads, width, horizon
        self.frames = num_frames
        self.norm = torch.nn.LayerNorm(dim)
        pos_dim = 2 + num_frames + 2  # relative (y, x), frame one-hot, which hand
        self.score = torch.nn.Sequential(torch.nn.Linear(dim + pos_dim, 64), torch.nn.GELU(),
                                         torch.nn.Linear(64, heads))
        self.value = torch.nn.Linear(dim + pos_dim, heads * width)
        code = 9 * 2 + 2 + 2  # the head's move at 9 horizons, hand, position at K
        self.out = torch.nn.Sequential(torch.nn.Linear(heads * width + code, hidden), torch.nn.GELU(),
                                       torch.nn.Linear(hidden, horizon * 2))
        torch.nn.init.zeros_(self.out[-1].weight)  # untrained: the head's forecast exactly
        torch.nn.init.zeros_(self.out[-1].bias)

    def forward(self, x, pos, hand, cen, mean):
        """x (B, S, d) tokens, pos (S, 3), hand (B,) 0/1, cen (B, 2) position at K, mean (B, 36, 2)."""
        b, s, _ = x.shape
        rel = (pos[None, :, 1:] - cen[:, None]) * 4.0  # (B, S, 2)
        frame = torch.nn.functional.one_hot((pos[:, 0] * (self.frames - 1)).round().long(),
                                            self.frames).float()[None].expand(b, -1, -1)
        side = torch.nn.functional.one_hot(hand.long(), 2).float()  # (B, 2)
        feats = torch.cat([self.norm(x), rel, frame, side[:, None].expand(-1, s, -1)], -1)
        attn = self.score(feats).softmax(1)  # (B, S, heads)
        vals = self.value(feats).view(b, s, self.heads, self.width)
        pooled = torch.einsum("bsh,bshw->bhw", attn, vals).reshape(b, -1)
        pick = mean[:, 3::4] * 10.0  # (B, 9, 2)
        z = torch.cat([pooled, pick.reshape(b, -1), side, cen], -1)
        return self.out(z).view(b, self.horizon, 2) * 0.1


def errors_px(pred: np.ndarray, truth: np.ndarray, ok: np.ndarray, episode: np.ndarray) -> dict:
    """Mean Euclidean error per sample (px), averaged over its known frames."""
    e = np.sqrt((((pred - truth) * PX) ** 2).sum(-1))  # (N, 36)
    per = (e * ok).sum(1) / np.maximum(ok.sum(1), 1)
    keep = ok.any(1)
    return {"per": per[keep], "episode": episode[keep]}


def episode_ci(diff: np.ndarray, episode: np.ndarray, n: int = 4000, seed: int = 0):
    rng = np.random.default_rng(seed)
    eps = np.unique(episode)
    groups = [diff[episode == e] for e in eps]
    sums = np.array([g.sum() for g in groups])
    counts = np.array([len(g) for g in groups])
    idx = rng.integers(0, len(eps), (n, len(eps)))
    boot = sums[idx].sum(1) / counts[idx].sum(1)
    return float(diff.mean()), float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def gated(mean: np.ndarray, expected: np.ndarray, gate: float = 1.0) -> np.ndarray:
    """The motion layer's confidence gate on a move (``HandMotionHead.move``), with the head's
    expected squared error."""
    m2 = (mean ** 2).sum(-1)
    return mean * (m2 / np.maximum(m2 + gate * expected, 1e-12))[..., None]


def corrected(correction, d: dict, batch: int = 256) -> np.ndarray:
    """The head's mean of every sample of ``d`` plus ``correction(d, idx)``, without gradients."""
    with torch.no_grad():
        out = [correction(d, np.arange(i, min(i + batch, len(d["w"])))).numpy()
               for i in range(0, len(d["w"]), batch)]
    return d["mean"] + np.concatenate(out)


def train_epochs(model, correction, s: dict, v: dict, epochs: int, batch: int = 64, lr: float = 1e-3,
                 weight_decay: float = 0.05, keep_best: bool = False, log=None) -> list[float]:
    """Fit ``model`` so the head's mean plus ``correction(d, idx)`` ((len(idx), 36, 2) for the
    samples ``idx`` of ``d``) meets the true moves of ``s``: the squared error (x10) over the
    known frames. Logs each epoch's training loss and validation error on ``v``, with the
    episode interval of its difference from the head's mean; returns the validation errors.
    ``keep_best``: end with the weights of the best epoch (chosen on ``v`` itself)."""
    log = log or (lambda line: print(line, flush=True))
    opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=weight_decay)
    rng = np.random.default_rng(0)
    base = errors_px(v["mean"], v["truth"], v["ok"], v["episode"])["per"]
    best, best_state, history = np.inf, None, []
    for ep in range(epochs):
        t0 = time.time()
        model.train()
        order = rng.permutation(len(s["w"]))
        total = []
        for i in range(0, len(order), batch):
            j = order[i:i + batch]
            err = (torch.from_numpy(s["mean"][j]) + correction(s, j) - torch.from_numpy(s["truth"][j])) * 10.0
            m = torch.from_numpy(s["ok"][j]).float()
            loss = ((err ** 2).sum(-1) * m).sum() / m.sum().clamp_min(1.0)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total.append(loss.item())
        model.eval()
        e = errors_px(corrected(correction, v), v["truth"], v["ok"], v["episode"])
        mean, lo, hi = episode_ci(e["per"] - base, e["episode"])
        history.append(float(e["per"].mean()))
        log(f"epoch {ep}: train loss {np.mean(total):.4f}, val {history[-1]:.3f} px, minus head mean "
            f"{mean:+.3f} [{lo:+.3f}, {hi:+.3f}] ({time.time() - t0:.0f} s)")
        if keep_best and history[-1] < best:
            best, best_state = history[-1], {k: t.clone() for k, t in model.state_dict().items()}
    if keep_best:
        model.load_state_dict(best_state)
    return history


def column_correction(model, names: tuple[str, ...]):
    """``train_epochs``'s correction for a readout of per-sample columns: ``model`` called on
    those columns of the samples, in order."""
    return lambda d, j: model(*(torch.from_numpy(d[n][j]) for n in names))


def token_correction(model, pos):
    """``train_epochs``'s correction for a token readout: the samples' tokens, hand, position,
    head's mean."""
    def correction(d, j):
        x = torch.from_numpy(d["x"][d["w"][j]].astype(np.float32))
        return model(x, pos, torch.from_numpy(d["h"][j]), torch.from_numpy(d["cen"][j]),
                     torch.from_numpy(d["mean"][j]))
    return correction


def main(argv=None) -> int:
    args = parse_args(argv)
    torch.manual_seed(0)
    tr, va = load(args.train, args.source), load(args.val, args.source)
    s, v = samples(tr, args.source), samples(va, args.source)
    pos = token_positions(tr["grid"], s["x"].shape[1])
    if args.only_predicted:
        first = (int(tr["grid"][1]) * int(tr["grid"][2])) * 4  # 4 observed latent frames at K = 12
        for d in (s, v):
            d["x"] = d["x"][:, first:]
        pos = pos[first:]
    print(f"{len(s['w'])} train hand windows ({len(np.unique(s['episode']))} episodes), "
          f"{len(v['w'])} val ({len(np.unique(v['episode']))})", flush=True)
    model = HandReadout(s["x"].shape[-1], int(tr["grid"][0]), heads=args.heads, width=args.width,
                        hidden=args.hidden)
    correction = token_correction(model, pos)
    train_epochs(model, correction, s, v, args.epochs, lr=args.lr, weight_decay=args.weight_decay,
                 keep_best=True)
    rows = {"held": np.zeros_like(v["truth"]), "head mean": v["mean"],
            "head move (gated)": va["move"][v["w"], v["h"]], "mean + readout": corrected(correction, v)}
    rows["mean + readout, gated"] = gated(rows["mean + readout"], va["error"][v["w"], v["h"]])
    base = errors_px(rows["head mean"], v["truth"], v["ok"], v["episode"])
    for name, p in rows.items():
        e = errors_px(p, v["truth"], v["ok"], v["episode"])
        m, lo, hi = episode_ci(e["per"] - base["per"], e["episode"])
        print(f"{name:20s} {e['per'].mean():7.3f} px   minus head mean {m:+.3f} [{lo:+.3f}, {hi:+.3f}]")
    if args.save:
        torch.save(model.state_dict(), args.save)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

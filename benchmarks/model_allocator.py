"""The model process's malloc: prediction time, page faults and resident memory of the bundled
model under each allocator setting, alternating, in one run.

    python benchmarks/model_allocator.py                       # 5 rounds x 10 predictions
    python benchmarks/model_allocator.py --rounds 1 --predictions 2   # smoke

Each round starts one fresh process per setting, in turn (the order rotates every round), set
up as the node's model process is (``lean_imports.hide_unused_packages``, then the setting, one
torch thread, as the node gives a 2-core machine), loads the bundled predictor and times
``--predictions`` predictions of one synthetic 480x640 window at the checkpoint's publishing
size after 3 untimed ones. Settings:

* ``fixed``: ``allocator.tune_allocator()`` alone (the model process before huge pages);
* ``fixed+hugepages``: the same plus ``GLIBC_TUNABLES=glibc.malloc.hugetlb=1`` (what
  ``allocator.model_process_env`` gives the model process now);
* ``adaptive``: glibc's own settings (for reference: fewer faults, more memory; see
  ``allocator.tune_allocator``).

It prints, per setting, the median milliseconds per prediction with a bootstrap interval over
the rounds, the gain against ``fixed`` (the median over rounds of each round's median ratio,
with its interval), minor page faults per prediction, and the process's RSS and huge pages at
the end. The machine is shared: alternating in one run puts its phases on every setting alike.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: the repository root holds the benchmarks package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

SETTINGS = ("fixed", "fixed+hugepages", "adaptive")
WARMUP = 3
CAMERA_HW = (480, 640)


def _child(setting: str, predictions: int) -> dict:
    """Run in the setting's own process; returns its measurements."""
    from dtwm_model.network.lean_imports import hide_unused_packages
    from dtwm_ros.allocator import tune_allocator

    hide_unused_packages()
    if setting != "adaptive":
        tune_allocator()
    import torch

    from benchmarks.gpu_check import random_window
    from benchmarks.node_soak import rollup_kb
    from dtwm_model.inference.predictor import Predictor

    torch.set_num_threads(1)
    predictor = Predictor.from_checkpoint(None, device="cpu")
    window, out_hw = random_window(predictor.cfg, hw=CAMERA_HW), predictor.publish_hw
    totals, faults = [], []
    for i in range(WARMUP + predictions):
        f0, t0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt, time.perf_counter()
        predictor.predict(window, generator=torch.Generator().manual_seed(0), out_hw=out_hw)
        if i >= WARMUP:
            totals.append(1e3 * (time.perf_counter() - t0))
            faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
    rollup = rollup_kb("self", ("Rss", "AnonHugePages"))
    return {"ms": totals, "faults": faults, "rss_mib": rollup.get("Rss", 0) / 1024,
            "huge_mib": rollup.get("AnonHugePages", 0) / 1024}


def _run_child(setting: str, predictions: int) -> dict:
    from dtwm_ros.allocator import TUNABLES_ENV, model_process_env

    env = {k: v for k, v in os.environ.items() if k != TUNABLES_ENV}
    if setting == "fixed+hugepages":
        env = model_process_env(env)
    out = subprocess.run([sys.executable, __file__, "--child", setting, "--predictions",
                          str(predictions)], env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"setting {setting}: exit {out.returncode}\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def summarise(runs: dict[str, list[dict]], seed: int = 0) -> list[dict]:
    """One row per setting: ms per prediction (median of the round medians, interval over
    rounds), the gain against ``fixed`` (round-paired ratio of medians), faults, RSS."""
    from dtwm_eval.stats import bootstrap_median  # not at the top: a child hides scipy first

    rng = np.random.default_rng(seed)
    base = np.array([np.median(r["ms"]) for r in runs["fixed"]])
    rows = []
    for setting, rounds in runs.items():
        med = np.array([np.median(r["ms"]) for r in rounds])
        ms, gain = bootstrap_median(med, rng), bootstrap_median(base / med, rng)
        rows.append({"setting": setting, "ms": ms[0], "ms_ci": ms[1:], "gain_vs_fixed": gain[0],
                     "gain_ci": gain[1:],
                     "faults_per_prediction": float(np.median([np.median(r["faults"]) for r in rounds])),
                     "rss_mib": float(np.median([r["rss_mib"] for r in rounds])),
                     "huge_mib": float(np.median([r["huge_mib"] for r in rounds]))})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5, help="fresh processes per setting")
    ap.add_argument("--predictions", type=int, default=10, help="timed predictions per process")
    ap.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=SETTINGS)
    ap.add_argument("--out", help="write summary.json here")
    ap.add_argument("--child", choices=SETTINGS, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(_child(a.child, a.predictions)))
        return 0
    settings = ["fixed"] + [s for s in a.settings if s != "fixed"]
    runs: dict[str, list[dict]] = {s: [] for s in settings}
    for r in range(a.rounds):
        for s in settings[r % len(settings):] + settings[:r % len(settings)]:
            runs[s].append(_run_child(s, a.predictions))
            print(f"round {r + 1}/{a.rounds} {s}: median {np.median(runs[s][-1]['ms']):.0f} ms",
                  file=sys.stderr, flush=True)
    rows = summarise(runs)
    print(f"model process malloc, bundled model, 1 torch thread, {a.rounds} rounds x "
          f"{a.predictions} predictions, load average {os.getloadavg()[0]:.2f}")
    for row in rows:
        print(f"  {row['setting']:16s} {row['ms']:6.0f} ms [{row['ms_ci'][0]:.0f}, {row['ms_ci'][1]:.0f}]"
              f"  gain {row['gain_vs_fixed']:.2f}x [{row['gain_ci'][0]:.2f}, {row['gain_ci'][1]:.2f}]"
              f"  faults/prediction {row['faults_per_prediction']:7.0f}  RSS {row['rss_mib']:.0f} MiB"
              f" (huge pages {row['huge_mib']:.0f})")
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        with open(os.path.join(a.out, "summary.json"), "w") as f:
            json.dump({"rounds": a.rounds, "predictions": a.predictions, "rows": rows,
                       "runs": runs}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Does the online self-evaluation delay predictions? The node's own latency, with it on and off.

    python benchmarks/self_eval_latency.py --minutes 4 --out docs/results/spread/latency

One predictor process (bundled model) and a looped 30 Hz replay (``node_soak.py``'s bag), as
``node_soak.py`` runs them. Every ``--switch`` seconds this process flips the node's
``self_evaluation`` parameter (parameter service, as ``ros2 param set``), so both conditions
see the same load on the machine, interleaved. Each prediction's latency (the predictor
status' ``latency_ms``: window complete -> all messages built and the first published) is
classed by the ``self_evaluation`` status carried in the same diagnostics array ("disabled"
or not), so no prediction is classed by guesswork about when a switch took effect. Prints the
median latency in each condition and the difference of medians (on - off) with a
percentile-bootstrap 95% interval (``scipy.stats.bootstrap``, independent samples), and how
many predictions were scored meanwhile.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from node_soak import _make_bag  # noqa: E402
from online_vs_trivial import stop_process  # noqa: E402


class _Latencies:
    """(latency_ms, self-evaluation on) of each new prediction, and the scored count."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray

        self.rows: list[tuple[float, bool]] = []
        self.scored = 0
        self.counters: dict[str, str] = {}
        self._seen = 0
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)

    def _on_diag(self, msg) -> None:
        from dtwm_msg_adapters import contract as C
        from dtwm_msg_adapters.diagnostics import by_task, read_diagnostics

        tasks = by_task(read_diagnostics(msg))
        pred, ev = tasks.get(C.DIAG_TASK_PREDICTOR), tasks.get(C.DIAG_TASK_SELF_EVAL)
        if pred is None or ev is None:
            return
        try:
            n, lat = int(pred.number("predictions")), pred.number(C.DIAG_KEY_LATENCY)
            self.scored = max(self.scored, int(float(ev.values.get("scored", "0"))))
            self.counters = {k: v for k, v in ev.values.items()
                             if k.startswith("dropped/") or k in ("scored", "frames_matched")}
        except ValueError:
            return
        if n > self._seen and np.isfinite(lat):  # a new prediction's latency
            self._seen = n
            self.rows.append((lat, not ev.message.startswith("disabled")))


def _set(client, value: bool) -> None:
    from rclpy.parameter import Parameter

    future = client.set_parameters([Parameter("self_evaluation", value=value)])
    t0 = time.monotonic()
    while not future.done() and time.monotonic() - t0 < 10:
        time.sleep(0.05)


def _difference(on: np.ndarray, off: np.ndarray) -> dict:
    from scipy.stats import bootstrap

    res = bootstrap((on, off), lambda a, b: np.median(a) - np.median(b), vectorized=False,
                    n_resamples=5000, method="percentile", random_state=np.random.default_rng(0))
    return {"median_on_ms": float(np.median(on)), "median_off_ms": float(np.median(off)),
            "p90_on_ms": float(np.percentile(on, 90)), "p90_off_ms": float(np.percentile(off, 90)),
            "difference_ms": float(np.median(on) - np.median(off)),
            "low_ms": float(res.confidence_interval.low),
            "high_ms": float(res.confidence_interval.high), "n_on": len(on), "n_off": len(off)}


def run(args) -> dict:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter_client import AsyncParameterClient

    from dtwm_ros.spin import BackgroundSpin

    bag = _make_bag(args.frames)
    py = sys.executable
    node = subprocess.Popen([py, "-m", "dtwm_ros.predictor_node"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    rclpy.init()
    me = rclpy.create_node("dtwm_self_eval_latency")
    rec = _Latencies(me)
    client = AsyncParameterClient(me, "/dtwm_predictor")
    ex = SingleThreadedExecutor()
    ex.add_node(me)
    spinner = BackgroundSpin(ex)
    player = None
    try:
        client.wait_for_services(timeout_sec=60.0)
        time.sleep(args.load_wait)
        player = subprocess.Popen([py, "-m", "dtwm_ros.replay_node", str(bag), "--loop",
                                   "--rate", str(args.rate)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        state, end = True, time.monotonic() + 60.0 * args.minutes
        while time.monotonic() < end and node.poll() is None:
            time.sleep(args.switch)
            state = not state
            _set(client, state)
    finally:
        for proc in (player, node):
            stop_process(proc, timeout=60)  # a loaded machine may take most of a minute
        spinner.stop()
        me.destroy_node()
        rclpy.try_shutdown()
    rows = rec.rows[args.warmup:]  # the first predictions load caches
    on = np.array([lat for lat, s in rows if s])
    off = np.array([lat for lat, s in rows if not s])
    if len(on) < 3 or len(off) < 3:
        raise SystemExit(f"too few predictions ({len(on)} on, {len(off)} off)")
    return {**_difference(on, off), "scored": rec.scored, "minutes": args.minutes,
            "switch_s": args.switch, "rate": args.rate, "self_evaluation": rec.counters}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=4.0)
    ap.add_argument("--switch", type=float, default=20.0, help="seconds between flips")
    ap.add_argument("--frames", type=int, default=300, help="frames of the looped episode")
    ap.add_argument("--load-wait", type=float, default=8.0)
    ap.add_argument("--rate", type=float, default=1.0, help="replay rate (1 = 30 Hz)")
    ap.add_argument("--warmup", type=int, default=3, help="first predictions left out")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    r = run(args)
    text = (f"latency (window -> published), self-evaluation on: median {r['median_on_ms']:.0f} ms "
            f"(p90 {r['p90_on_ms']:.0f}, n={r['n_on']}); off: median {r['median_off_ms']:.0f} ms "
            f"(p90 {r['p90_off_ms']:.0f}, n={r['n_off']})\n"
            f"on - off: {r['difference_ms']:+.0f} ms [{r['low_ms']:+.0f}, {r['high_ms']:+.0f}] "
            f"(95% bootstrap of the difference of medians); {r['scored']} predictions scored; "
            f"self-evaluation counters at the end: {r['self_evaluation']}")
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "summary.json").write_text(json.dumps(r, indent=1) + "\n")
        (args.out / "README.md").write_text(
            f"# Self-evaluation on / off: the node's latency\n\n`python benchmarks/"
            f"self_eval_latency.py --minutes {args.minutes:g} --switch {args.switch:g} --rate "
            f"{args.rate:g} --out "
            f"{args.out}`\n\n```\n{text}\n```\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

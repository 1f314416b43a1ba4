"""Online latency of the running predictor under a live 30 Hz replay, and the rate it sustains.

    python benchmarks/online_latency.py --out docs/results/online_latency
    python benchmarks/online_latency.py --periods 1.0 --episodes 1 --frames 120      # smoke

Separate processes, as a robot runs them (``online_vs_trivial.py``'s machinery): held-out
episodes of a fresh synthetic corpus (seed 1) -> one rosbag2 each (``dtwm bag``'s converter);
one predictor executable (bundled model, its checkpoint's sampler unless ``--param``
overrides), set to each ``prediction_period`` of the sweep in turn through its parameter
service (as an operator would), each bag replayed at 30 Hz by the replay executable for each
period, and this process listening. Measured here, on one clock:

* **latency**: arrival of the camera frame stamped t_K (this process subscribes to the camera
  too) -> arrival of that prediction's 36th frame (stamp t_K + its last offset on the planner
  message; the first frame to arrive with that stamp: a later prediction can only repeat it
  later). p50 / p90 / max over predictions;
* **windows dropped**: the node's ``windows_dropped`` (a window replaced before the model took
  it), its ``window/windows_emitted`` and the stamp-time prediction starts (one per period):
  under a starved CPU windows also fail to form (input callbacks late), which is a loss too;
* **stage timings**: the node's per-prediction ``timing/<stage>_ms`` diagnostics (window
  assembly, queue, input building, observed-block cache, each denoising step, decode, messages
  built, publishing), medians;
* **sustained rate**: the shortest period with 0 windows dropped and every start predicted.

``--baseline-param model_process:=false`` runs the whole sweep first with the model on a thread
of the node's process (the way before the model process), then the default, on the same bags,
and prints the difference of p50 and p90 at the 1.0 s period with 95 % bootstrap intervals.

Targets (issue #12, 2 cores): p90 < 0.6 s at the 1.0 s default period, 0 drops there, 0 drops
at 0.5 s or shorter. The load average before and after each period is printed beside it (the
machine is shared).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from online_vs_trivial import make_bags, start_predictor, stop_process, wait_until_loaded  # noqa: E402

TARGET_P90_S, TARGET_PERIOD_S = 0.6, 0.5


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", default="", help="checkpoint folder (default: bundled)")
    p.add_argument("--episodes", type=int, default=2, help="held-out synthetic episodes (one bag each)")
    p.add_argument("--frames", type=int, default=450, help="frames per episode (30 Hz)")
    p.add_argument("--seed", type=int, default=1, help="corpus seed (the default trains on 0)")
    p.add_argument("--periods", type=float, nargs="+", default=[1.0, 0.5, 0.33, 0.25])
    p.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                   help="extra predictor parameter (e.g. num_inference_steps:=30)")
    p.add_argument("--baseline-param", action="append", default=[], metavar="NAME:=VALUE",
                   help="also run the whole sweep first with these parameters added (e.g. "
                        "model_process:=false, the model on a thread of the node's process) and "
                        "print the difference at the 1.0 s period with a bootstrap interval")
    p.add_argument("--timeout", type=float, default=1200.0, help="give up after this many seconds")
    p.add_argument("--settle", type=float, default=3.0, help="after a bag, wait this long for outputs (s)")
    p.add_argument("--work", type=Path, default=None, help="corpus / bag folder (default: temporary)")
    p.add_argument("--out", type=Path, default=None, help="write summary.json and summary.md here")
    return p.parse_args(argv)


class ArrivalListener:
    """Arrival times (monotonic) of camera frames and predicted frames by stamp, planner
    messages, and the node's per-prediction timings. Callbacks only store; nothing decodes."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Image
        from trajectory_msgs.msg import JointTrajectory

        from dtwm_data import keys
        from dtwm_msg_adapters import contract as C

        self.lock = threading.Lock()
        self.camera: dict[int, float] = {}
        self.frames: dict[int, float] = {}
        self.plans: list[tuple[int, int]] = []  # (t_K ns, last frame offset ns)
        self.timings: list[dict[str, float]] = []
        self.dropped = self.emitted = 0
        self._seen_predictions = 0
        reliable = QoSProfile(depth=2 * keys.PREDICT_FRAMES, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(Image, C.TOPIC_CAMERA, self._on_camera, QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE))
        node.create_subscription(Image, C.TOPIC_PREDICTED_FRAMES, self._on_frame, reliable)
        node.create_subscription(JointTrajectory, C.TOPIC_PREDICTION, self._on_plan, 10)
        node.create_subscription(DiagnosticArray, C.TOPIC_DIAGNOSTICS, self._on_diag, 10)

    @staticmethod
    def _ns(msg) -> int:
        return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)

    def _on_camera(self, msg) -> None:
        now = time.monotonic()
        with self.lock:
            self.camera.setdefault(self._ns(msg), now)

    def _on_frame(self, msg) -> None:
        now = time.monotonic()
        with self.lock:
            self.frames.setdefault(self._ns(msg), now)

    def _on_plan(self, msg) -> None:
        from dtwm_msg_adapters.prediction import msg_to_prediction

        pred = msg_to_prediction(msg)
        with self.lock:
            self.plans.append((self._ns(msg), int(pred.frame_offsets_ns[-1])))

    def _on_diag(self, msg) -> None:
        from dtwm_msg_adapters.diagnostics import read_diagnostics

        st = next((s for name, s in read_diagnostics(msg).items() if name.endswith("predictor")), None)
        if st is None:
            return
        values = dict(st.values)
        with self.lock:
            self.dropped = int(float(values.get("windows_dropped", self.dropped)))
            self.emitted = int(float(values.get("window/windows_emitted", self.emitted)))
            n = int(float(values.get("predictions", 0)))
            if n > self._seen_predictions:
                self._seen_predictions = n
                self.timings.append({k[len("timing/"):-len("_ms")]: float(v) for k, v in values.items()
                                     if k.startswith("timing/")})

    def new_predictor(self) -> None:
        """A new predictor process: its counts start again from 0."""
        with self.lock:
            self.dropped = self.emitted = self._seen_predictions = 0

    def reset(self) -> tuple[int, int]:
        """Forget what was recorded; returns the node's running counts (dropped, emitted)."""
        with self.lock:
            self.camera.clear(), self.frames.clear(), self.plans.clear(), self.timings.clear()
            return self.dropped, self.emitted

    def latencies(self) -> list[float]:
        """Seconds from the t_K camera frame's arrival to the 36th frame's, per prediction."""
        with self.lock:
            out = []
            for t_k, last in self.plans:
                a, b = self.camera.get(t_k), self.frames.get(t_k + last)
                if a is not None and b is not None:
                    out.append(b - a)
            return out


def _load() -> float:
    return os.getloadavg()[0]


def stage_medians(timings: list[dict[str, float]]) -> dict[str, float]:
    """Median ms per stage over predictions (stages first, then each denoising step)."""
    if not timings:
        return {}
    names = sorted({k for t in timings for k in t}, key=lambda k: (k.startswith("step_"), k))
    return {k: float(np.median([t[k] for t in timings if k in t])) for k in names}


def set_period(node, period: float, deadline: float) -> None:
    """``prediction_period`` of the running predictor, through its parameter service."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(node, "dtwm_predictor")
    if not client.wait_for_services(timeout_sec=max(1.0, deadline - time.monotonic())):
        raise TimeoutError("the predictor's parameter services did not appear")
    future = client.set_parameters([Parameter("prediction_period", value=float(period))])
    while not future.done():
        if time.monotonic() > deadline:
            raise TimeoutError("setting prediction_period timed out")
        time.sleep(0.05)
    (result,) = future.result().results
    if not result.successful:
        raise RuntimeError(f"prediction_period:={period} refused: {result.reason}")


def run_period(args, period: float, bags, listener, deadline: float) -> dict:
    """Replay every bag at 30 Hz with the predictor at ``period``; what arrived, measured."""
    set_period(listener.recorder, period, deadline)
    dropped0, emitted0 = listener.reset()
    load_before, t0 = _load(), time.monotonic()
    for bag in bags:
        subprocess.run([sys.executable, "-m", "dtwm_ros.replay_node", str(bag),
                        "--wait-for-subscribers", "10", "--delay", "0.5"], capture_output=True,
                       text=True, timeout=max(10.0, deadline - time.monotonic()), check=True)
    time.sleep(args.settle)
    played = time.monotonic() - t0
    lat = np.array(listener.latencies())
    starts = int(sum(np.floor((args.frames - 13) / 30.0 / period) + 1 for _ in bags))
    r = {"period_s": period, "predictions": len(listener.plans), "prediction_starts": starts,
         "windows_emitted": listener.emitted - emitted0,
         "windows_dropped": listener.dropped - dropped0, "load_before": round(load_before, 2),
         "load_after": round(_load(), 2), "wall_s": round(played, 1),
         "stages_ms": stage_medians(listener.timings)}
    if len(lat):
        r["latency_s"] = {"p50": float(np.median(lat)), "p90": float(np.percentile(lat, 90)),
                          "max": float(lat.max()), "n": int(len(lat))}
        r["latencies_s"] = [round(float(x), 4) for x in lat]  # each prediction's, to pool runs
    return r


def sustained(r: dict) -> bool:
    """0 windows dropped, every start of the stamp timeline formed a window (90%: the count of
    starts is estimated from the frame count) and every window became a prediction."""
    return (r["windows_dropped"] == 0 and r["predictions"] >= 0.9 * r["prediction_starts"]
            and r["predictions"] >= r.get("windows_emitted", 0))


def report(results: list[dict], params: list[str]) -> str:
    lines = [f"predictor parameters: {' '.join(params) or 'checkpoint defaults'}",
             f"{'period s':>9}{'preds':>7}{'starts':>7}{'windows':>8}{'dropped':>9}{'p50 s':>8}"
             f"{'p90 s':>8}{'max s':>8}{'load':>12}"]
    for r in results:
        lat = r.get("latency_s", {})
        lines.append(f"{r['period_s']:>9g}{r['predictions']:>7}{r['prediction_starts']:>7}"
                     f"{r.get('windows_emitted', 0):>8}{r['windows_dropped']:>9}{lat.get('p50', float('nan')):>8.3f}"
                     f"{lat.get('p90', float('nan')):>8.3f}{lat.get('max', float('nan')):>8.3f}"
                     f"{r['load_before']:>6.2f}/{r['load_after']:<5.2f}")
    first = results[0]
    lines.append("stage medians (ms) at period %g: " % first["period_s"] + ", ".join(
        f"{k} {v:.1f}" for k, v in first["stages_ms"].items()))
    clean = [r["period_s"] for r in results if sustained(r)]
    lines.append(f"shortest period sustained (0 windows dropped, every start predicted): {min(clean):g} s"
                 if clean else "no period sustained (0 windows dropped and every start predicted)")
    default = next((r for r in results if r["period_s"] == 1.0), None)
    if default and "latency_s" in default:
        lines.append(f"targets: p90 {default['latency_s']['p90']:.3f} s (< {TARGET_P90_S}), dropped at 1.0 s "
                     f"{default['windows_dropped']} of {default['prediction_starts']} starts, "
                     f"{default['predictions']} predicted (0 dropped, all predicted), sustained "
                     f"{min(clean) if clean else 'none'} (<= {TARGET_PERIOD_S})")
    return "\n".join(lines)


def sweep(args, params: list[str], bags, listener, log: Path, deadline: float) -> list[dict]:
    """One predictor with ``params``, every period of the sweep."""
    listener.new_predictor()
    node = start_predictor(args.checkpoint, args.periods[0], log,
                           extra=[a for p in params for a in ("-p", p)])
    results = []
    try:
        wait_until_loaded(listener.recorder, node, log, deadline)
        for period in args.periods:
            results.append(run_period(args, period, bags, listener, deadline))
            print(report(results[-1:], params).splitlines()[2], flush=True)
    finally:
        stop_process(node, timeout=15)
    return results


def compare(baseline: list[dict], new: list[dict], draws: int = 2000) -> str:
    """New minus baseline at the 1.0 s period: p50 and p90 latency with 95 % bootstrap
    intervals (predictions resampled within each run), and the windows dropped."""
    a, b = (next((r for r in rs if r["period_s"] == 1.0), None) for rs in (baseline, new))
    if not (a and b and a.get("latencies_s") and b.get("latencies_s")):
        return "no comparison: a run without latencies at the 1.0 s period"
    x, y = np.array(a["latencies_s"]), np.array(b["latencies_s"])
    rng = np.random.default_rng(0)
    lines = ["new - baseline at the 1.0 s period (95 % bootstrap interval):"]
    for name, q in (("p50", 50), ("p90", 90)):
        d = [np.percentile(rng.choice(y, len(y)), q) - np.percentile(rng.choice(x, len(x)), q)
             for _ in range(draws)]
        lo, hi = np.percentile(d, [2.5, 97.5])
        lines.append(f"  latency {name}: {np.percentile(y, q):.3f} - {np.percentile(x, q):.3f} = "
                     f"{np.percentile(y, q) - np.percentile(x, q):+.3f} s [{lo:+.3f}, {hi:+.3f}]")
    lines.append(f"  windows dropped: {b['windows_dropped']} vs {a['windows_dropped']} of "
                 f"{b['prediction_starts']} starts; model total (stage median) "
                 f"{b['stages_ms'].get('total', float('nan')):.0f} vs "
                 f"{a['stages_ms'].get('total', float('nan')):.0f} ms")
    return "\n".join(lines)


def main(argv=None) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from dtwm_ros.prediction_recorder import PredictionRecorder
    from dtwm_ros.spin import BackgroundSpin

    args = parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    deadline = time.monotonic() + args.timeout
    with tempfile.TemporaryDirectory(prefix="dtwm_latency_") as tmp:
        work = args.work or Path(tmp)
        bags = [bag for _, bag in make_bags(work, args.episodes, args.frames, args.seed)]
        rclpy.init()
        recorder = PredictionRecorder("dtwm_latency_benchmark", keep_frames=False)
        listener = ArrivalListener(recorder)
        listener.recorder = recorder  # its 1 Hz statuses tell when the model is up
        executor = SingleThreadedExecutor()
        executor.add_node(recorder)
        spinner = BackgroundSpin(executor)
        ways = ([("baseline", args.param + args.baseline_param)] if args.baseline_param else [])
        ways.append(("new" if args.baseline_param else "", args.param))
        runs = {}
        try:
            for name, params in ways:
                if runs:
                    time.sleep(args.settle)  # the last predictor's teardown is not measured
                runs[name] = sweep(args, params, bags, listener, work / f"predictor{name}.log",
                                   deadline)
        finally:
            spinner.stop()
            recorder.destroy_node()
            rclpy.try_shutdown()
    texts = [(f"== {name}\n" if name else "") + report(results, params)
             for (name, params), results in zip(ways, runs.values())]
    if args.baseline_param:
        texts.append(compare(runs["baseline"], runs["new"]))
    text = "\n\n".join(texts)
    results = runs[ways[-1][0]]
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        meta = {"episodes": args.episodes, "frames": args.frames, "seed": args.seed, "params": args.param,
                "baseline_params": args.baseline_param, "cpu_count": os.cpu_count()}
        extra = {"baseline_results": runs["baseline"]} if args.baseline_param else {}
        (args.out / "summary.json").write_text(
            json.dumps({**meta, "results": results, **extra}, indent=1) + "\n")
        cmd = "python benchmarks/online_latency.py " + " ".join(sys.argv[1:] if argv is None else argv)
        (args.out / "summary.md").write_text(f"# Online latency\n\n`{cmd}`\n\n```\n{text}\n```\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Resident memory of the predictor by phase, with a breakdown (issue #29, item 4).

    python benchmarks/node_memory.py --compare --out docs/results/node_memory  # before/after
    python benchmarks/node_memory.py --replay-s 20 --flood-s 20          # a quick look
    python benchmarks/node_memory.py --library-pages keep                 # the node as before

The node (bundled default, CPU, autostart) runs in this process, so its memory can be taken
apart; a held-out synthetic bag is replayed into it by ``replay --loop`` in a child process
(``benchmarks/node_soak.py``'s bag and RSS reading). Phases, VmRSS after each:

1. ``import``: ``dtwm_ros.predictor_node`` and rclpy imported;
2. ``libraries``: the model code imported (torch, diffusers, transformers, peft ...);
3. ``configure``: the node built and active (model, text encoder, codec loaded);
4. ``replay``: ``--replay-s`` (60) seconds of the 30 Hz bag, predictions running;
5. ``flood``: ``--flood-s`` (90) seconds of the bag at ``--rate 2`` (60 Hz camera) plus 1 kHz
   pressure on both gloves published from this process; the growth across it is reported.

Breakdown: the tensors' bytes of the model, codec and text encoder; ``tracemalloc`` (started
after configure: Python-level allocations still held, grouped by source folder -- window
buffers, self-evaluation, publishing / message copies, model code, rclpy, other) and its own
overhead; glibc's ``mallinfo2`` (heap in use, free but still mapped: fragmentation);
``/proc/self/smaps`` after the replay (Rss, Pss, private dirty, shared clean, the GPU libraries'
share, the largest mappings); the torch CUDA allocator's statistics when ``--device cuda``.
``--compare`` runs the node once per ``DTWM_LIBRARY_PAGES`` setting (``dtwm_ros.library_pages``:
keep = the node as before, gpu, all = the default), each in a child process, one after the
other, and prints every report and a before/after table. The result is printed against the
targets (under 900 MiB after the replay, under +20 MiB across the flood) and the issue's
measured baseline (1,480 MiB, +145 MiB), and written to ``--out`` (summary.json, summary.md).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import subprocess
import sys
import threading
import time
import tracemalloc
from pathlib import Path

if __package__ in (None, ""):  # run as a script: the repository root holds `benchmarks`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TARGET_REPLAY_MIB, TARGET_FLOOD_GROWTH_MIB = 900.0, 20.0
BASELINE_REPLAY_MIB, BASELINE_FLOOD_GROWTH_MIB = 1480.0, 145.0  # issue #29, measured before
CATEGORIES = (  # tracemalloc: the first pattern found in a traceback's files names its category
    ("window buffers", ("dtwm_data/window", "data/window")),
    ("self-evaluation", ("self_evaluation", "dtwm_eval/online", "evaluation/online")),
    ("publishing / message copies", ("dtwm_ros/outputs", "msg_adapters", "_msgs/")),
    ("model code", ("dtwm_model/", "/model/")),
    ("rclpy", ("rclpy/",)),
)


def rss_mib() -> float:
    from benchmarks.node_soak import _proc_kb

    return _proc_kb(os.getpid()) / 1024


class _MallInfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                                               "usmblks", "fsmblks", "uordblks", "fordblks",
                                               "keepcost")]


def mallinfo() -> dict | None:
    """glibc heap figures, MiB: in use, free inside the heap (fragmentation), mmapped."""
    try:
        fn = ctypes.CDLL("libc.so.6").mallinfo2
    except (OSError, AttributeError):
        return None
    fn.restype = _MallInfo2
    m = fn()
    return {"heap_in_use": m.uordblks / 2**20, "heap_free": m.fordblks / 2**20,
            "mmapped": m.hblkhd / 2**20, "arena": m.arena / 2**20}


def smaps_breakdown(top: int = 8) -> dict:
    """MiB resident by kind (/proc/self/smaps): the rollup (Rss, Pss, private dirty = this
    process's own, shared clean = library pages other processes may share), the GPU libraries'
    share (``dtwm_ros.library_pages``) and the largest mappings by file."""
    from dtwm_ros.library_pages import GPU_LIBRARY, read_mappings

    maps = read_mappings()
    total = {k: round(sum(m.get(k, 0) for m in maps) / 1024, 1)
             for k in ("Rss", "Pss", "Private_Dirty", "Shared_Clean", "Anonymous")}
    by_file: dict[str, float] = {}
    for m in maps:
        name = os.path.basename(m["path"]) if m["path"].startswith("/") else (m["path"] or "[anon]")
        by_file[name] = by_file.get(name, 0.0) + m.get("Rss", 0) / 1024
    gpu = sum(v for k, v in by_file.items() if GPU_LIBRARY.match(k))
    largest = sorted(by_file.items(), key=lambda kv: -kv[1])[:top]
    return {**total, "gpu_libraries": round(gpu, 1),
            "largest": {k: round(v, 1) for k, v in largest}}


def tensor_mib(module) -> float:
    if module is None:
        return 0.0
    return sum(t.numel() * t.element_size()
               for t in (*module.parameters(), *module.buffers())) / 2**20


def traced_by_category(snapshot: tracemalloc.Snapshot) -> dict[str, float]:
    """MiB held per category, each allocation counted once (its innermost matching frame)."""
    out = {name: 0.0 for name, _ in CATEGORIES}
    out["other"] = 0.0
    for stat in snapshot.statistics("traceback"):
        files = [f.filename for f in stat.traceback]
        name = next((n for n, pats in CATEGORIES if any(p in f for f in files for p in pats)),
                    "other")
        out[name] += stat.size / 2**20
    return {k: round(v, 2) for k, v in out.items()}


class Pressure1kHz:
    """Both gloves' pressure at ``hz`` from a thread, stamped on the wall clock (the flood)."""

    def __init__(self, node, hz: float = 1000.0):
        from sensor_msgs.msg import Image

        from dtwm_data import keys
        from dtwm_data.channels import onhand_mask
        from dtwm_msg_adapters import contract as C
        from dtwm_msg_adapters.pressure import grid_to_raster
        from dtwm_msg_adapters.types import ros_types

        import numpy as np

        types, mask = ros_types(), onhand_mask()
        # one message per glove, re-stamped: building a raster per message would cap the rate
        self.msgs = {h: grid_to_raster(np.where(mask[keys.HANDS.index(h)], 0.1, np.nan)
                                       .astype(np.float32), h, types=types, stamp=1.0)
                     for h in keys.HANDS}
        self.pubs = {h: node.create_publisher(Image, C.TOPIC_PRESSURE[h], 50) for h in keys.HANDS}
        self.hz, self.sent = hz, 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        self.started = start = time.monotonic()
        while not self._stop.is_set():
            t = time.time_ns()
            for h, pub in self.pubs.items():
                msg = self.msgs[h]
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
                pub.publish(msg)
            self.sent += 1
            time.sleep(max(0.0, start + self.sent / self.hz - time.monotonic()))

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(5)


def _replay(bag: Path, rate: float) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dtwm_ros.replay_node", str(bag), "--loop",
                             "--rate", str(rate)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        proc.kill()


def _wait(what, timeout: float, step: float = 0.2) -> bool:
    deadline = time.monotonic() + timeout
    while not what():
        if time.monotonic() > deadline:
            return False
        time.sleep(step)
    return True


def run(args) -> dict:
    phases: dict[str, float] = {}
    import rclpy  # noqa: F401

    import dtwm_ros.predictor_node as PN

    phases["import"] = rss_mib()
    import dtwm_model.inference.predictor  # noqa: F401 - what the first configure imports

    phases["libraries"] = rss_mib()
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter

    from benchmarks.node_soak import _make_bag
    from dtwm_ros.spin import BackgroundSpin

    bag = _make_bag(args.frames)
    rclpy.init()
    node = PN.PredictorNode(parameter_overrides=[Parameter("device", value=args.device)])
    ex = MultiThreadedExecutor(num_threads=4)
    ex.add_node(node)
    spinner = BackgroundSpin(ex)
    out: dict = {"device": args.device, "bag_frames": args.frames,
                 "replay_s": args.replay_s, "flood_s": args.flood_s,
                 "pressure_hz_asked": args.pressure_hz}
    try:
        if not _wait(lambda: node.lifecycle == "active", 600):
            raise RuntimeError(f"the node did not become active: {node.loop.load_error}")
        phases["configure"] = rss_mib()
        p = node.loop.bundle.predictor
        out["tensors_mib"] = {"model": round(tensor_mib(p.model), 2),
                              "codec": round(tensor_mib(getattr(p, "codec", None)), 2),
                              "text encoder": round(tensor_mib(getattr(p.text, "encoder", None)), 2)}
        tracemalloc.start(8)
        replay = _replay(bag, 1.0)
        during: list[float] = []  # one reading a second: RSS rises and falls with each prediction
        try:
            t_end = time.monotonic() + args.replay_s
            while time.monotonic() < t_end:
                time.sleep(min(1.0, max(0.0, t_end - time.monotonic())))
                during.append(rss_mib())
        finally:
            _stop(replay)
        phases["replay"] = rss_mib()
        last = during[-10:]
        out["replay_rss"] = {"max": round(max(during), 1),
                             "last_10s_mean": round(sum(last) / len(last), 1)}
        out["predictions_replay"] = node.loop.snapshot()["predictions"]
        out["traced_after_replay_mib"] = traced_by_category(tracemalloc.take_snapshot())
        out["mallinfo_after_replay"] = mallinfo()
        out["smaps_after_replay"] = smaps_breakdown()
        flood = _replay(bag, 2.0)
        samples = []
        try:
            with Pressure1kHz(node, args.pressure_hz) as pressure:
                t_end = time.monotonic() + args.flood_s
                while time.monotonic() < t_end:
                    time.sleep(1.0)
                    samples.append(rss_mib())
                out["pressure_messages_sent"] = 2 * pressure.sent
                out["pressure_hz_achieved"] = round(
                    pressure.sent / (time.monotonic() - pressure.started), 1)
        finally:
            _stop(flood)
        phases["flood"] = samples[-1]
        out["flood"] = {"start": phases["replay"], "end": samples[-1], "peak": max(samples),
                        "growth": samples[-1] - phases["replay"]}
        out["traced_after_flood_mib"] = traced_by_category(tracemalloc.take_snapshot())
        out["tracemalloc_overhead_mib"] = round(tracemalloc.get_tracemalloc_memory() / 2**20, 1)
        tracemalloc.stop()
        out["mallinfo_after_flood"] = mallinfo()
        loop = node.loop.snapshot()
        out["predictions_total"], out["windows_dropped"] = loop["predictions"], loop["windows_dropped"]
        if args.device.startswith("cuda"):
            import torch

            out["torch_cuda_mib"] = {k: v / 2**20 for k, v in torch.cuda.memory_stats().items()
                                     if k in ("allocated_bytes.all.current",
                                              "reserved_bytes.all.current")}
    finally:
        spinner.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    out["rss_mib"] = {k: round(v, 1) for k, v in phases.items()}
    return out


def report(s: dict) -> str:
    r, f = s["rss_mib"], s["flood"]
    lines = [f"predictor RSS by phase (MiB, {s['device']}):"]
    prev = 0.0
    for k, v in r.items():
        lines.append(f"  {k:<10} {v:8.1f}  ({v - prev:+.1f})")
        prev = v
    lines += [
        f"after replay: {r['replay']:.0f} MiB  target < {TARGET_REPLAY_MIB:.0f}: "
        f"{'MET' if r['replay'] < TARGET_REPLAY_MIB else 'NOT MET'}  (issue #29's baseline "
        f"{BASELINE_REPLAY_MIB:.0f})",
        f"during the replay (a reading a second): max {s['replay_rss']['max']:.0f}, mean of the "
        f"last 10 s {s['replay_rss']['last_10s_mean']:.0f} MiB",
        f"flood growth: {f['growth']:+.1f} MiB (peak {f['peak']:.0f})  target < "
        f"+{TARGET_FLOOD_GROWTH_MIB:.0f}: {'MET' if f['growth'] < TARGET_FLOOD_GROWTH_MIB else 'NOT MET'}"
        f"  (issue #29's baseline +{BASELINE_FLOOD_GROWTH_MIB:.0f})",
        f"tensors MiB: {s['tensors_mib']}",
        f"tracemalloc after replay MiB: {s['traced_after_replay_mib']}",
        f"tracemalloc after flood MiB: {s['traced_after_flood_mib']} (tracemalloc's own "
        f"{s['tracemalloc_overhead_mib']} MiB is in the RSS above)",
        f"smaps after replay MiB: {s['smaps_after_replay']}",
        f"glibc heap after replay: {s['mallinfo_after_replay']}",
        f"glibc heap after flood: {s['mallinfo_after_flood']}",
        f"predictions: {s['predictions_replay']} in the replay, {s['predictions_total']} in all; "
        f"windows dropped: {s['windows_dropped']}; pressure messages sent in the flood: "
        f"{s.get('pressure_messages_sent')} ({s.get('pressure_hz_achieved')} Hz per glove "
        f"achieved of the {s.get('pressure_hz_asked')} asked)",
    ]
    return "\n".join(lines)


CONFIGS = {  # --compare: label -> DTWM_LIBRARY_PAGES of the child run (the first: baseline)
    "baseline (library pages kept, as before)": "keep",
    "GPU libraries' pages released": "gpu",
    "all clean library pages released (the default)": "all",
}


def compare(args, argv: list[str]) -> tuple[dict, str]:
    """Both configurations, each in its own process (imports cannot be undone in one), one
    after the other on the same machine; their reports and a before/after table."""
    import tempfile

    rest = [a for a in argv if a != "--compare"]
    rest = [a for i, a in enumerate(rest) if a != "--out" and (i == 0 or rest[i - 1] != "--out")]
    runs, texts = {}, []
    with tempfile.TemporaryDirectory() as tmp:
        for label, mode in CONFIGS.items():
            path = Path(tmp) / "summary.json"
            subprocess.run([sys.executable, __file__, *rest, "--library-pages", mode,
                            "--json-out", str(path)], check=True, stdout=subprocess.DEVNULL)
            runs[label] = json.loads(path.read_text())
            texts.append(f"== {label}\n{report(runs[label])}")
    labels, (b, *others) = list(runs), list(runs.values())
    n = others[-1]
    rows = [f"{'RSS MiB':<28}" + "".join(f"{m:>9}" for m in CONFIGS.values())]
    for k in b["rss_mib"]:
        rows.append(f"{k:<28}" + "".join(f"{r['rss_mib'][k]:9.1f}" for r in runs.values()))
    for k in ("max", "last_10s_mean"):
        rows.append(f"{'replay ' + k:<28}" + "".join(f"{r['replay_rss'][k]:9.1f}"
                                                     for r in runs.values()))
    for k in ("Pss", "Private_Dirty", "Shared_Clean", "gpu_libraries"):
        rows.append(f"{k + ' after replay':<28}"
                    + "".join(f"{r['smaps_after_replay'][k]:9.1f}" for r in runs.values()))
    rows.append(f"{'flood growth':<28}" + "".join(f"{r['flood']['growth']:+9.1f}"
                                                  for r in runs.values()))
    for label, r in zip(labels[1:], others):
        rows.append(f"{label}: after replay {r['rss_mib']['replay'] - b['rss_mib']['replay']:+.1f}"
                    f" MiB against the baseline")
    rows.append(f"after replay, the default: {n['rss_mib']['replay']:.0f} MiB, target < "
                f"{TARGET_REPLAY_MIB:.0f}: "
                f"{'MET' if n['rss_mib']['replay'] < TARGET_REPLAY_MIB else 'NOT MET'}; flood "
                f"growth {n['flood']['growth']:+.1f}, target < +{TARGET_FLOOD_GROWTH_MIB:.0f}: "
                f"{'MET' if n['flood']['growth'] < TARGET_FLOOD_GROWTH_MIB else 'NOT MET'}")
    text = "\n\n".join(texts) + "\n\n== before / after (one invocation)\n" + "\n".join(rows)
    return {CONFIGS[k]: v for k, v in runs.items()}, text


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--replay-s", type=float, default=60.0)
    ap.add_argument("--flood-s", type=float, default=90.0)
    ap.add_argument("--pressure-hz", type=float, default=1000.0)
    ap.add_argument("--frames", type=int, default=150, help="frames of the looped episode")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--library-pages", choices=("keep", "gpu", "all"), default=None,
                    help="DTWM_LIBRARY_PAGES for the node (dtwm_ros.library_pages; keep = the "
                         "node as before)")
    ap.add_argument("--compare", action="store_true",
                    help="run the node once per --library-pages setting, one process each, and "
                         "print them all with a before/after table")
    ap.add_argument("--json-out", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.compare:
        summary, text = compare(args, argv)
    else:
        from dtwm_ros.library_pages import MODE_ENV, library_pages_mode

        if args.library_pages:
            os.environ[MODE_ENV] = args.library_pages
        os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
        from dtwm_ros.prediction_loop import tune_allocator

        tune_allocator()  # what the predictor executable does first (dtwm_ros.predictor_node.main)
        summary = run(args)
        summary["library_pages"] = library_pages_mode()
        text = report(summary)
        if args.json_out:
            args.json_out.write_text(json.dumps(summary, indent=1) + "\n")
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        cmd = " ".join(["python benchmarks/node_memory.py", *argv])
        (args.out / "summary.md").write_text(
            f"# Predictor memory by phase\n\n`{cmd}`\n\n```\n{text}\n```\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

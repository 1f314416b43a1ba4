"""Resident memory of the predictor by phase, with a breakdown (issue #29, item 4).

    python benchmarks/node_memory.py --way compare --out docs/results/node_memory
    python benchmarks/node_memory.py --way process --replay-s 20 --flood-s 20   # a quick look

``--way`` (``WAYS``): ``main`` imports the libraries with the real ``torch._dynamo``
(``DTWM_FULL_IMPORTS=1``, main's way), ``new`` through ``dtwm_model.network.library_imports``
(the compiler deferred), the model on a thread of the node's process (``model_process:=false``);
``process`` the same imports with the model in a process of its own (the node's default).
``compare`` (the default) runs new and process, ``both`` main and new, each in its own child
process, one after the other, and prints them side by side.

The node (bundled default, CPU, autostart) runs in this process, so its memory can be taken
apart (with ``process``, its model process's smaps_rollup is read beside it and the two are
summed: RSS counts the pages they share twice, PSS splits them); a held-out synthetic bag is
replayed into it by ``replay --loop`` in a child process (``benchmarks/node_soak.py``'s bag and
RSS reading). Phases, smaps_rollup after each (Rss, Pss,
Private_Dirty, Anonymous: ``ROLLUP_FIELDS``):

1. ``import``: ``dtwm_ros.predictor_node`` and rclpy imported;
2. ``libraries``: the model code imported (torch, diffusers, transformers, peft ...);
3. ``configure``: the node built and active (model, text encoder, codec loaded);
4. ``replay``: ``--replay-s`` (60) seconds of the 30 Hz bag, predictions running;
5. ``flood``: ``--flood-s`` (90) seconds of the bag at ``--rate 2`` (60 Hz camera) plus 1 kHz
   pressure on both gloves published from this process; the growth across it is reported.

Phases 4 and 5 are read once the stream has stopped and the node has been idle for
``SETTLE_QUIET_S`` (:func:`settle`), so the growth across the flood compares what the node keeps
after each. What is in flight is sampled during both (0.5-1.5 s apart, each process's own RSS
beside the sum: :func:`spread`) and reported beside them.

Breakdown: private dirty memory by mapping (heap, anonymous, each package's libraries); the
import costs of the libraries one by one in a fresh process (CPU, modules, RSS, private, VmHWM);
RSS about every second of the replay (how much the single figure after it varies); the heavy
libraries loaded in the node at the end; the tensors' bytes of the model, codec and text
encoder; ``tracemalloc`` (started after configure: Python-level allocations still held,
grouped by source folder -- window buffers, self-evaluation, inputs decoded, publishing /
message copies, model code, rclpy, other -- and by allocating line of this repository) and its own overhead; glibc's
``mallinfo2`` (heap in use, free but still mapped: fragmentation); the torch CUDA allocator's
statistics when ``--device cuda``. The result is printed against the targets (under 900 MiB
after the replay, under +20 MiB across the flood) and the issue's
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
    # decoded in the input callbacks: the window buffer holds the camera frames it decoded
    # (allocated in msg_adapters/image.py, so they were counted as publishing copies before)
    ("inputs decoded (the window's camera frames)", ("dtwm_ros/wiring",)),
    ("publishing / message copies", ("dtwm_ros/outputs", "msg_adapters", "_msgs/")),
    ("model code", ("dtwm_model/", "/model/")),
    ("rclpy", ("rclpy/",)),
)


ROLLUP_FIELDS = ("Rss", "Pss", "Private_Dirty", "Anonymous")
"""smaps_rollup figures reported by phase: resident, proportional (shared pages split), the
private pages written to (what no other process can share and the kernel cannot drop), and
anonymous memory (heap, mmapped blocks, thread stacks, libraries' written .bss)."""
FULL_IMPORTS_ENV = "DTWM_FULL_IMPORTS"  # dtwm_model.network.library_imports.FULL_IMPORTS_ENV
WAYS = {  # name -> (environment, what it is, the node's model_process)
    "main": ({FULL_IMPORTS_ENV: "1"}, "main's way: the libraries import the real torch._dynamo", False),
    "new": ({FULL_IMPORTS_ENV: "0"}, "compiler-free imports (dtwm_model.network.library_imports)",
            False),
    "process": ({FULL_IMPORTS_ENV: "0"}, "compiler-free imports, the model in a process of its own "
                "(model_process, the node's default since session 22)", True),
}
GROUPS = {"both": ("main", "new"), "compare": ("new", "process")}
"""``--way`` names that run several ways, each in its own child process, side by side."""
MODEL_IMPORT = ("the model code", "import dtwm_model.inference.predictor")
IMPORT_STEPS = {  # way -> steps in order, each measured after the ones before it (import_costs)
    "main": (("torch", "import torch"),
             ("torch._dynamo", "import torch._dynamo"),
             ("transformers' UMT5 (the text encoder)",
              "import transformers.models.umt5.modeling_umt5"),
             ("peft", "import peft"),
             ("diffusers' Wan transformer", "import diffusers.models.transformers.transformer_wan"),
             MODEL_IMPORT),
    "new": (("torch", "import torch"), MODEL_IMPORT),
    "process": (("torch", "import torch"), MODEL_IMPORT),  # (in the model process)
}
HEAVY = ("torch._dynamo", "torch._inductor", "sympy", "triton", "transformers", "peft",
         "scipy.stats", "diffusers")
"""Libraries reported as loaded or not after each import step."""


def rss_mib() -> float:
    from benchmarks.node_soak import _proc_kb

    return _proc_kb(os.getpid()) / 1024


def memory_mib(pid: int | str = "self") -> dict[str, float]:
    """``ROLLUP_FIELDS`` of /proc/<pid>/smaps_rollup, MiB."""
    from benchmarks.node_soak import rollup_kb

    return {k: round(v / 1024, 1) for k, v in rollup_kb(pid, ROLLUP_FIELDS).items()}


def _mapping_group(name: str) -> str:
    """A mapping's name in /proc/<pid>/smaps -> its group: [heap], [anon], [stack], or the
    installed package (site-packages/<package>) or library file it comes from."""
    if not name:
        return "[anon]"
    if name.startswith("["):
        return "[stack]" if name.startswith("[stack") else name
    if "site-packages/" in name:
        return name.split("site-packages/", 1)[1].split("/", 1)[0]
    return Path(name).name


def private_by_mapping(text: str, top: int = 10) -> dict[str, float]:
    """Private_Dirty MiB per mapping group of an smaps text, the ``top`` largest then "rest".

    Anonymous memory right after a library's file mapping is usually that library's .bss
    (``libcublasLt`` writes ~80 MiB of its own at load); it is named "[anon]" here, since smaps
    does not say whose it is."""
    sums: dict[str, int] = {}
    group = "[anon]"
    for line in text.splitlines():
        head = line.split(maxsplit=1)[0] if line.strip() else ""
        if "-" in head and not head.endswith(":"):  # a mapping's first line
            fields = line.split()
            group = _mapping_group(fields[5] if len(fields) > 5 else "")
        elif head == "Private_Dirty:":
            sums[group] = sums.get(group, 0) + int(line.split()[1])
    ranked = sorted(sums.items(), key=lambda kv: -kv[1])
    out = {k: round(v / 1024, 1) for k, v in ranked[:top]}
    out["rest"] = round(sum(v for _, v in ranked[top:]) / 1024, 1)
    return out


_IMPORT_COSTS_CHILD = """
import json, os, sys, time
from benchmarks.node_memory import HEAVY, memory_mib
from benchmarks.node_soak import _proc_kb
for label, stmt in json.loads(sys.argv[1]):
    n, t = len(sys.modules), time.process_time()
    exec(stmt)
    print(json.dumps({"step": label, "cpu_s": round(time.process_time() - t, 2),
                      "modules": len(sys.modules) - n, **memory_mib(),
                      "max_rss": round(_proc_kb(os.getpid(), "VmHWM") / 1024, 1),
                      "loaded": [m for m in HEAVY if m in sys.modules]}), flush=True)
"""


def import_costs(steps, env: dict[str, str] | None = None) -> list[dict]:
    """Each step's CPU seconds, modules, smaps_rollup figures and max RSS (VmHWM: getrusage's
    would carry the parent's over the exec) after it, in a fresh
    child process (``env`` added to this one's) importing the steps in order: a library's cost
    is what it adds to the ones before."""
    root = Path(__file__).resolve().parents[1]
    res = subprocess.run([sys.executable, "-c", _IMPORT_COSTS_CHILD, json.dumps(steps)],
                         cwd=root, capture_output=True, text=True, timeout=600,
                         env={**os.environ, **(env or {})})
    if res.returncode != 0:
        raise RuntimeError(f"import_costs child failed: {res.stderr[-2000:]}")
    return [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]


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


def tensor_mib(module) -> float:
    if module is None:
        return 0.0
    return sum(t.numel() * t.element_size()
               for t in (*module.parameters(), *module.buffers())) / 2**20


def category(files: list[str]) -> str:
    """The first of ``CATEGORIES`` that one of a traceback's ``files`` matches, else "other"."""
    return next((n for n, pats in CATEGORIES if any(p in f for f in files for p in pats)), "other")


def traced_by_category(snapshot: tracemalloc.Snapshot) -> dict[str, float]:
    """MiB held per category, each allocation counted once: in the first category of
    ``CATEGORIES`` that a file of its traceback matches."""
    out = {name: 0.0 for name, _ in CATEGORIES}
    out["other"] = 0.0
    for stat in snapshot.statistics("traceback"):
        out[category([f.filename for f in stat.traceback])] += stat.size / 2**20
    return {k: round(v, 2) for k, v in out.items()}


def top_sites(snapshot: tracemalloc.Snapshot, n: int = 8) -> dict[str, float]:
    """MiB held per allocating line of this repository (the innermost frame of a traceback
    outside site-packages), the ``n`` largest."""
    sums: dict[str, float] = {}
    for stat in snapshot.statistics("traceback"):
        ours = [f for f in stat.traceback if "site-packages" not in f.filename
                and "/lib/python3" not in f.filename]
        key = (f"{Path(ours[-1].filename).parent.name}/{Path(ours[-1].filename).name}:"
               f"{ours[-1].lineno}") if ours else "(library)"
        sums[key] = sums.get(key, 0.0) + stat.size / 2**20
    return {k: round(v, 2) for k, v in sorted(sums.items(), key=lambda kv: -kv[1])[:n]}


class Pressure1kHz:
    """Both gloves' pressure at ``hz`` from a thread, stamped on the wall clock (the flood)."""

    def __init__(self, node, hz: float = 1000.0):
        import numpy as np
        from sensor_msgs.msg import Image

        from dtwm_data import keys
        from dtwm_data.channels import onhand_mask
        from dtwm_msg_adapters import contract as C
        from dtwm_msg_adapters.pressure import grid_to_raster
        from dtwm_msg_adapters.types import ros_types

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


SETTLE_QUIET_S, SETTLE_TIMEOUT_S = 1.5, 30.0


def settle(loop, quiet_s: float = SETTLE_QUIET_S, timeout: float = SETTLE_TIMEOUT_S,
           step: float = 0.05) -> float:
    """After a stream stopped: wait until ``loop`` (the node's prediction loop) has had nothing
    running or waiting for ``quiet_s`` (at most ``timeout``); returns the seconds waited. A
    phase read then is what the node keeps; read at once, it also held whatever one prediction
    had in flight (a single reading swung 50-90 MiB with it, sessions 21-29), so the growth
    across the flood compared two moments of the prediction cycle, not what the flood left."""
    start = time.monotonic()
    quiet_since = None
    while time.monotonic() - start < timeout:
        now = time.monotonic()
        if loop.busy:
            quiet_since = None
        elif quiet_since is None:
            quiet_since = now
        elif now - quiet_since >= quiet_s:
            break
        time.sleep(step)
    return round(time.monotonic() - start, 2)


def _wait(what, timeout: float, step: float = 0.2) -> bool:
    deadline = time.monotonic() + timeout
    while not what():
        if time.monotonic() > deadline:
            return False
        time.sleep(step)
    return True


def run(args) -> dict:
    phases: dict[str, dict[str, float]] = {}
    import rclpy  # noqa: F401

    import dtwm_ros.predictor_node as PN

    phases["import"] = memory_mib()
    remote = WAYS[args.way][2]
    if not remote:  # in its own process the model's libraries are not imported here
        import dtwm_model.inference.predictor  # noqa: F401 - what the first configure imports

        phases["libraries"] = memory_mib()
    model_phases: dict[str, dict[str, float]] = {}
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter

    from benchmarks.node_soak import _make_bag, _proc_kb, sample_waits
    from dtwm_ros.spin import BackgroundSpin

    bag = _make_bag(args.frames)
    rclpy.init()
    node = PN.PredictorNode(parameter_overrides=[Parameter("device", value=args.device),
                                                 Parameter("model_process", value=remote)])

    def both_mib() -> tuple[float, float]:
        """RSS of the node's process and of its model process (0 without one); their sum counts
        the shared pages twice."""
        pid = node.loop.snapshot()["model_pid"]
        return rss_mib(), (0.0 if pid is None else _proc_kb(pid) / 1024)

    def phase(name: str) -> None:
        phases[name] = memory_mib()
        pid = node.loop.snapshot()["model_pid"]
        if pid is not None:
            model_phases[name] = memory_mib(pid)

    ex = MultiThreadedExecutor(num_threads=4)
    ex.add_node(node)
    spinner = BackgroundSpin(ex)
    out: dict = {"device": args.device, "bag_frames": args.frames,
                 "replay_s": args.replay_s, "flood_s": args.flood_s,
                 "pressure_hz_asked": args.pressure_hz}
    try:
        if not _wait(lambda: node.lifecycle == "active", 600):
            raise RuntimeError(f"the node did not become active: {node.loop.load_error}")
        phase("configure")
        p = node.loop.bundle.predictor
        out["tensors_mib"] = None if remote else {  # (in the model process: not reachable here)
            "model": round(tensor_mib(p.model), 2),
            "codec": round(tensor_mib(getattr(p, "codec", None)), 2),
            "text encoder": round(tensor_mib(getattr(p.text, "encoder", None)), 2)}
        tracemalloc.start(8)
        replay = _replay(bag, 1.0)
        replay_rss = []  # about every second: how much the single figure after the replay can vary
        waits = sample_waits()  # at random points of the prediction cycle (its docstring)
        try:
            t_end = time.monotonic() + args.replay_s
            while time.monotonic() < t_end:
                time.sleep(min(next(waits), max(0.0, t_end - time.monotonic())))
                replay_rss.append(both_mib())
        finally:
            _stop(replay)
        out["replay_rss_second_half"] = spread(replay_rss[len(replay_rss) // 2:])
        out["settled_s"] = {"replay": settle(node.loop)}
        phase("replay")
        out["private_by_mapping_after_replay_mib"] = private_by_mapping(
            Path("/proc/self/smaps").read_text())
        out["predictions_replay"] = node.loop.snapshot()["predictions"]
        snap = tracemalloc.take_snapshot()
        out["traced_after_replay_mib"] = traced_by_category(snap)
        out["traced_sites_after_replay_mib"] = top_sites(snap)
        del snap
        out["mallinfo_after_replay"] = mallinfo()
        flood = _replay(bag, 2.0)
        samples = []
        try:
            with Pressure1kHz(node, args.pressure_hz) as pressure:
                t_end = time.monotonic() + args.flood_s
                while time.monotonic() < t_end:
                    time.sleep(next(waits))
                    samples.append(both_mib())
                out["pressure_messages_sent"] = 2 * pressure.sent
                out["pressure_hz_achieved"] = round(
                    pressure.sent / (time.monotonic() - pressure.started), 1)
        finally:
            _stop(flood)
        out["settled_s"]["flood"] = settle(node.loop)
        phase("flood")
        start, end = (phases[k]["Rss"] + model_phases.get(k, {}).get("Rss", 0.0)
                      for k in ("replay", "flood"))
        late = spread(samples[len(samples) // 2:])  # taken as the replay's second half is
        median = late["median"]
        out["flood"] = {"start": start, "end": end, "peak": max(map(sum, samples)),
                        "growth": end - start, "last_reading": sum(samples[-1]),
                        "median_second_half": median,
                        "median_growth": median - out["replay_rss_second_half"]["median"],
                        "second_half": late}
        out["traced_after_flood_mib"] = traced_by_category(tracemalloc.take_snapshot())
        out["tracemalloc_overhead_mib"] = round(tracemalloc.get_tracemalloc_memory() / 2**20, 1)
        tracemalloc.stop()
        out["mallinfo_after_flood"] = mallinfo()
        loop = node.loop.snapshot()
        out["predictions_total"], out["windows_dropped"] = loop["predictions"], loop["windows_dropped"]
        out["loaded_at_the_end"] = [m for m in HEAVY if m in sys.modules]
        if args.device.startswith("cuda"):
            import torch

            out["torch_cuda_mib"] = {k: v / 2**20 for k, v in torch.cuda.memory_stats().items()
                                     if k in ("allocated_bytes.all.current",
                                              "reserved_bytes.all.current")}
    finally:
        spinner.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    out["model_process"] = remote
    out["memory_mib"] = phases  # the node's process
    out["model_memory_mib"] = model_phases  # its model process (phases after it started)
    out["rss_mib"] = {k: v["Rss"] + model_phases.get(k, {}).get("Rss", 0.0) for k, v in phases.items()}
    out["pss_mib"] = {k: v["Pss"] + model_phases.get(k, {}).get("Pss", 0.0) for k, v in phases.items()}
    out["private_dirty_mib"] = {k: v["Private_Dirty"] + model_phases.get(k, {}).get("Private_Dirty", 0.0)
                                for k, v in phases.items()}
    return out


def spread(samples: list[tuple[float, float]]) -> dict:
    """Min / median / max of the summed readings, and each process's own (``node``, ``model``),
    so a swing can be told to one of them."""
    def one(values) -> dict:
        v = sorted(values)
        return {"min": v[0], "median": v[len(v) // 2], "max": v[-1]}

    return {**one(map(sum, samples)), "samples": len(samples),
            "node": one(s[0] for s in samples), "model": one(s[1] for s in samples)}


def _last(flood: dict) -> str:
    if "last_reading" not in flood:  # a summary from before the settled phases
        return ""
    return f", last reading in the flood {flood['last_reading']:.0f}"


def _by_process(what: str, spread_: dict) -> list[str]:
    """One line per process of a ``spread`` (none for a summary written before it had them)."""
    names = {"node": "the node's process", "model": "the model process"}
    return [f"  {name} in {what}: min / median / max "
            + " / ".join(f"{spread_[who][k]:.0f}" for k in ("min", "median", "max")) + " MiB"
            for who, name in names.items() if who in spread_]


def _met(ok: bool) -> str:
    return "MET" if ok else "NOT MET"


def report(s: dict) -> str:
    r, f = s["rss_mib"], s["flood"]
    lines = [f"predictor memory by phase (MiB, {s['device']}; smaps_rollup, change from the "
             f"phase before in brackets):",
             "  phase      " + "".join(f"{k:>22}" for k in ROLLUP_FIELDS)]
    for who, table in (("node's process", s["memory_mib"]),
                       ("model process", s.get("model_memory_mib") or {})):
        prev: dict[str, float] = {}
        for phase, m in table.items():
            lines.append(f"  {phase:<10} " + "".join(
                f"{m[k]:10.1f} ({m[k] - prev.get(k, 0.0):+8.1f})" for k in ROLLUP_FIELDS)
                + f"  {who}")
            prev = m
    both = " (the node's process + its model process: RSS counts their shared pages twice, "
    lines += [
        *([both + f"PSS splits them: {s['pss_mib']['replay']:.0f} MiB after the replay, "
           f"against the target: {_met(s['pss_mib']['replay'] < TARGET_REPLAY_MIB)})"]
          if s.get("model_process") else []),
        f"after replay: {r['replay']:.0f} MiB  target < {TARGET_REPLAY_MIB:.0f}: "
        f"{'MET' if r['replay'] < TARGET_REPLAY_MIB else 'NOT MET'}  (baseline "
        f"{BASELINE_REPLAY_MIB:.0f})",
        "RSS during the second half of the replay, sampled 0.5-1.5 s apart: min / median / max "
        + " / ".join(f"{s['replay_rss_second_half'][k]:.0f}" for k in ("min", "median", "max"))
        + f" MiB (the median against the target: {_met(s['replay_rss_second_half']['median'] < TARGET_REPLAY_MIB)})",
        *_by_process("the replay's second half", s["replay_rss_second_half"]),
        *_by_process("the flood's second half", f.get("second_half", {})),
        *([f"phases read once the node was idle for {SETTLE_QUIET_S} s: after "
           + ", ".join(f"{k} {v} s" for k, v in s["settled_s"].items())] if "settled_s" in s else []),
        f"flood growth: {f['growth']:+.1f} MiB (after the flood - after the replay; peak "
        f"{f['peak']:.0f}{_last(f)})  target < "
        f"+{TARGET_FLOOD_GROWTH_MIB:.0f}: {_met(f['growth'] < TARGET_FLOOD_GROWTH_MIB)}"
        f"  (baseline +{BASELINE_FLOOD_GROWTH_MIB:.0f})",
        *([f"flood growth of the medians (second half of the flood - second half of the replay; "
           f"each single reading above swings with what is in flight): {f['median_growth']:+.1f} "
           f"MiB: {_met(f['median_growth'] < TARGET_FLOOD_GROWTH_MIB)}"] if "median_growth" in f else []),
        f"tensors MiB: {s['tensors_mib']}",
        f"private dirty by mapping after replay MiB: {s['private_by_mapping_after_replay_mib']}",
        f"tracemalloc after replay MiB: {s['traced_after_replay_mib']}",
        f"tracemalloc after replay, by allocating line MiB: {s['traced_sites_after_replay_mib']}",
        f"tracemalloc after flood MiB: {s['traced_after_flood_mib']} (tracemalloc's own "
        f"{s['tracemalloc_overhead_mib']} MiB is in the RSS above)",
        f"glibc heap after replay: {s['mallinfo_after_replay']}",
        f"glibc heap after flood: {s['mallinfo_after_flood']}",
        f"predictions: {s['predictions_replay']} in the replay, {s['predictions_total']} in all; "
        f"windows dropped: {s['windows_dropped']}; pressure messages sent in the flood: "
        f"{s.get('pressure_messages_sent')} ({s.get('pressure_hz_achieved')} Hz per glove "
        f"achieved of the {s.get('pressure_hz_asked')} asked)",
        f"loaded in the node at the end: {s.get('loaded_at_the_end')}",
    ]
    if s.get("import_costs"):
        lines.append("import costs (a fresh process, each step after the ones above it; MiB):")
        prev = {}
        for c in s["import_costs"]:
            lines.append(f"  {c['step']:<38} cpu {c['cpu_s']:5.1f} s  +{c['modules']:5d} modules  "
                         + "  ".join(f"{k} {c[k]:6.1f} ({c[k] - prev.get(k, 0.0):+6.1f})"
                                     for k in ("Rss", "Private_Dirty"))
                         + f"  max RSS {c['max_rss']:.0f}")
            prev = c
        lines.append(f"  loaded after the model code: {s['import_costs'][-1]['loaded']}")
    return "\n".join(lines)


def side_by_side(ways: dict[str, dict]) -> str:
    """The ways' figures in columns: by phase (Rss, Private_Dirty), the targets, the imports."""
    names = list(ways)
    kinds = ("rss_mib", "pss_mib", "private_dirty_mib")  # each summed over the way's processes
    head = "".join(f"{n + ' ' + k[:-4]:>24}" for k in kinds for n in names)
    lines = ["side by side (MiB, the node's process plus any model process): "
             + ", ".join(f"{n} = {WAYS[n][1]}" for n in names), f"  {'phase':<10}{head}"]
    phases = dict.fromkeys(p for n in names for p in ways[n]["rss_mib"])
    for phase in phases:
        lines.append(f"  {phase:<10}" + "".join(
            f"{ways[n].get(k, {}).get(phase, float('nan')):24.1f}" for k in kinds for n in names))
    for n in names:
        s, r = ways[n], ways[n]["rss_mib"]["replay"]
        imp = s.get("import_costs") or [{}]
        cpu = sum(c.get("cpu_s", 0.0) for c in imp)
        lines.append(
            f"  {n}: after replay {r:.0f} MiB (target < {TARGET_REPLAY_MIB:.0f}: "
            f"{'MET' if r < TARGET_REPLAY_MIB else 'NOT MET'}), flood growth "
            f"{s['flood']['growth']:+.1f} (peak {s['flood']['peak']:.0f}), predictions "
            f"{s['predictions_total']}; import torch + the model code: cpu {cpu:.1f} s, max RSS "
            f"{imp[-1].get('max_rss', 0):.0f}, Private_Dirty {imp[-1].get('Private_Dirty', 0):.0f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--replay-s", type=float, default=60.0)
    ap.add_argument("--flood-s", type=float, default=90.0)
    ap.add_argument("--pressure-hz", type=float, default=1000.0)
    ap.add_argument("--frames", type=int, default=150, help="frames of the looped episode")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--no-import-costs", action="store_true",
                    help="skip the per-library import costs (a child process, ~20 s of CPU)")
    ap.add_argument("--way", choices=(*WAYS, *GROUPS), default="compare",
                    help="how the libraries are imported and where the model runs (WAYS); both "
                         "(main, new) and compare (new, process): each in its own child process, "
                         "one after the other, then side by side")
    ap.add_argument("--json", type=Path, default=None, help="(one way) write the summary")
    args = ap.parse_args(argv)
    if args.way in GROUPS:
        ways = {name: _run_way(name, argv if argv is not None else sys.argv[1:])
                for name in GROUPS[args.way]}
        text = "\n\n".join([*(f"== {n}: {WAYS[n][1]}\n{report(s)}" for n, s in ways.items()),
                             side_by_side(ways)])
        summary = {"ways": ways}
    else:
        summary = _one_way(args)
        text = report(summary)
        if args.json:
            args.json.write_text(json.dumps(summary) + "\n")
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        (args.out / "summary.md").write_text(
            f"# Predictor memory by phase\n\n`python benchmarks/node_memory.py --replay-s "
            f"{args.replay_s:g} --flood-s {args.flood_s:g} --way {args.way} --out {args.out}`"
            f"\n\n```\n{text}\n```\n")
    return 0


def _one_way(args) -> dict:
    """This process: the way's environment set before anything imports the model code."""
    os.environ.update(WAYS[args.way][0])
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    from dtwm_ros.allocator import tune_allocator
    from dtwm_ros.dds_profile import apply_default

    tune_allocator()  # what the predictor executable does first (dtwm_ros.predictor_node.main)
    apply_default()  # and its Fast DDS profile (the replay child inherits it: UDP either way)
    summary = {"way": args.way, **run(args)}
    if not args.no_import_costs:
        summary["import_costs"] = import_costs(IMPORT_STEPS[args.way], WAYS[args.way][0])
    return summary


def _run_way(name: str, argv: list[str]) -> dict:
    """One way in a child process of this script (imports are once per process)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "summary.json"
        subprocess.run([sys.executable, str(Path(__file__).resolve()), *child_args(argv, name, out)],
                       check=True, env={**os.environ, **WAYS[name][0]})
        return json.loads(out.read_text())


def child_args(argv: list[str], way: str, json_path: Path) -> list[str]:
    """This run's arguments for one way's child: --way / --json / --out replaced (the parent
    writes --out)."""
    keep, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a in ("--way", "--json", "--out"):
            skip = True
        elif not a.startswith(("--way=", "--json=", "--out=")):
            keep.append(a)
    return [*keep, "--way", way, "--json", str(json_path)]


if __name__ == "__main__":
    sys.exit(main())

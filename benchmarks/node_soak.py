"""Soak the predictor node: replay a synthetic 30 Hz bag on --loop into it and measure.

    python benchmarks/node_soak.py --minutes 30 --out docs/results/soak30   # the 30-min soak
    python benchmarks/node_soak.py --minutes 0.3                           # the suite's smoke

Starts ``predictor`` (bundled model) and ``replay BAG --loop`` (rate 1: the bag's 30 Hz camera,
two gloves and two hands) as separate processes, and in this process records every planner
message (one per prediction: on ``--loop`` the stamps repeat each pass, so predictions are
counted by message, not by ``t_K``) and every ``dtwm/predictor`` status. The predictor's
resident memory, its process's plus its model process's, is sampled about every second
(``sample_waits``: 0.5-1.5 s apart) from ``/proc/<pid>/status`` (VmRSS; VmHWM is the kernel's
peak, summed over the two), with each process's RSS and the two's PSS beside it. Prints, and
with ``--out`` writes (``summary.json``, ``rss.csv`` one row per sample of every series,
``summary.md``):

- predictions, latency (window complete -> last frame published, the node's own figure)
  median / p90 / max, windows dropped, messages dropped per topic, diagnostic levels seen;
- RSS from the first prediction on (warm): first sample, last, max, and the mean of the first and of the last minute,
  so a leak shows as growth rather than hiding in one number;
- the RSS slope after ``--warmup`` minutes, MiB/min, a least-squares line through the
  samples with its 95 % interval (Newey-West: the samples are autocorrelated over
  minutes, see ``HAC_LAG_S``; the target, issue #29, is under 0.5 MiB/min over 30 minutes),
  the slope of the per-minute lowest sample (a leak raises it), and the same line through
  each process's RSS and through the PSS, to say which process grows;
- latency p90 against the budget (``--budget-ms``, 600: from the t_K frame to the 36th
  predicted frame out; the node's ``latency_ms`` is that span, window complete -> last frame
  published in burst mode).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Iterator

import numpy as np


def _proc_kb(pid: int, field: str = "VmRSS") -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    return 0


def children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (the predictor's model process)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _tree_kb(pid: int, field: str = "VmRSS") -> int:
    """``field`` of ``pid`` plus its children's (their shared pages counted in each)."""
    return sum(_by_process_kb(pid, field).values())


def _by_process_kb(pid: int, field: str = "VmRSS", kids: list[int] | None = None) -> dict[str, int]:
    """``field`` of the node's process ("node") and of its children (``kids``, listed here when
    None; the first "model", any further "child2", ...)."""
    out = {"node": _proc_kb(pid, field)}
    for i, child in enumerate(children(pid) if kids is None else kids):
        try:
            out["model" if i == 0 else f"child{i + 1}"] = _proc_kb(child, field)
        except OSError:
            pass  # ended between the listing and the reading
    return out


def rollup_kb(pid: int | str, fields: tuple[str, ...]) -> dict[str, int]:
    """``fields`` of /proc/<pid>/smaps_rollup, KiB."""
    out = {}
    for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0].rstrip(":") in fields:
            out[parts[0].rstrip(":")] = int(parts[1])
    return out


def _pss_kb(pids: list[int]) -> int:
    """Proportional set size of ``pids``: shared pages split between them, so the sum counts
    each page once (RSS counts the libraries both processes map twice)."""
    total = 0
    for p in pids:
        try:
            total += rollup_kb(p, ("Pss",)).get("Pss", 0)
        except OSError:
            pass  # ended between the listing and the reading
    return total


# Contract key names, the same in revisions 1 and 2 of the interfaces (the status *names*
# changed: "dtwm/predictor" became "<node fqn>: predictor", so the status is found by suffix).
KEY_LATENCY, KEY_PREDICTIONS = "latency_ms", "predictions"
KEY_MISSED = "window/camera/missed_frames"


class _Listener:
    """Planner messages and predictor statuses, counted as they arrive (executor thread)."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        from trajectory_msgs.msg import JointTrajectory

        from dtwm_msg_adapters import contract as C
        from dtwm_msg_adapters.diagnostics import read_diagnostics

        self.read = read_diagnostics
        self.plans = 0
        self.levels: Counter = Counter()
        self.latency: list[float] = []
        self.stages: dict[str, list[float]] = {}  # timing/<stage>_ms of each prediction
        self.last_values: dict = {}
        self.self_eval: dict = {}  # the newest self_evaluation status's values
        self.messages: list[str] = []
        self.drops: list[str] = []  # the self-evaluation's first distinct drop messages
        self.missed: list[tuple[float, int]] = []  # (monotonic s, camera frames missed so far)
        self._predictions = 0
        self.lost = 0  # camera frames the middleware reported lost (message-lost events)
        self.key_lost = f"fault/lost/{C.TOPIC_CAMERA}"
        self.t0: float | None = None  # when the sampling began (``_sample``)
        self.cpu: list[tuple[float, ...]] = []  # (s since t0, /proc/stat's cpu jiffies), ``_sample``
        node.create_subscription(JointTrajectory, C.TOPIC_PREDICTION, self._on_plan, 50)
        node.create_subscription(DiagnosticArray, C.TOPIC_DIAGNOSTICS, self._on_diag, 50)

    def _on_plan(self, _msg) -> None:
        self.plans += 1

    def _on_diag(self, msg) -> None:
        statuses = self.read(msg)
        evaluation = next((st for name, st in statuses.items()
                           if name.endswith("self_evaluation")), None)
        if evaluation is not None:
            self.self_eval = dict(evaluation.values)
            drop = evaluation.message.partition("latest drop: ")[2]
            if drop and drop not in self.drops and len(self.drops) < 20:
                self.drops.append(drop)
        st = next((st for name, st in statuses.items() if name.endswith("predictor")), None)
        if st is None:
            return
        self.levels[int(st.level)] += 1
        self.last_values = dict(st.values)
        self.lost = int(_number(self.last_values.get(self.key_lost, "0")) or 0)
        missed = int(_number(self.last_values.get(KEY_MISSED, "0")) or 0)
        if missed > (self.missed[-1][1] if self.missed else 0):
            self.missed.append((time.monotonic(), missed))
        if st.level and st.message and st.message not in self.messages[-5:]:
            self.messages.append(st.message)
        try:  # a status of a new prediction carries its latency
            n, lat = int(st.number(KEY_PREDICTIONS)), st.number(KEY_LATENCY)
        except ValueError:  # MessageError: absent or not a number on this status
            return
        if n > self._predictions and np.isfinite(lat):
            self._predictions = n
            self.latency.append(lat)
            for key in st.values:
                if key.startswith("timing/") and not key.startswith("timing/step_"):
                    self.stages.setdefault(key[len("timing/"):-len("_ms")], []).append(
                        st.number(key))


def _make_bag(frames: int) -> Path:
    from dtwm_bags.convert import convert_episode
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    work = Path(tempfile.mkdtemp(prefix="dtwm_soak_"))
    (ep,) = synthesize_corpus(work / "corpus", config=SynthConfig(episodes=1, seed=5,
                                                                 frames=(frames, frames)))
    convert_episode(ep, work / "bag")
    return work / "bag"


def _wait_first_prediction(listener: _Listener, node, timeout: float) -> float:
    """Seconds until the first planner message: the soak is measured warm, from then on."""
    t0 = time.monotonic()
    while listener.plans == 0:
        if time.monotonic() - t0 > timeout or node.poll() is not None:
            raise RuntimeError(f"no prediction within {timeout:.0f} s (predictor {node.returncode})")
        time.sleep(0.2)
    return time.monotonic() - t0


SERIES = ("rss_mib", "node_rss_mib", "model_rss_mib", "pss_mib", "self_eval_mib")
"""The columns sampled each second (rss.csv): RSS summed, each process's, PSS summed, and the
frames the self-evaluation held (``frames_held_mib`` of its newest status, up to 1 s old)."""


def _held_mib(listener: _Listener) -> float:
    try:
        return float(listener.self_eval.get("frames_held_mib", "nan"))
    except ValueError:
        return float("nan")


SAMPLE_JITTER_S = 0.5
"""Each wait between two memory samples is 1 s +- up to this, drawn uniformly (``sample_waits``)."""


def sample_waits(seed: int = 0) -> Iterator[float]:
    """Endless waits between memory samples: 1 s on average, each drawn from 0.5-1.5 s.

    Why not exactly 1 s: the node predicts once a second of camera time, and memory in flight
    during a prediction (its window, activations, frames out) is tens of MiB. Samples locked to
    1 s of this machine's clock beat against that cycle: they fell at the same point of it for
    minutes, so in-flight memory was seen for 6-9 minutes and missed for the next (session 27's
    30-minute soaks, per-minute medians: the model process 697 MiB flat, then 710-737; the node's
    process 142-147, then 155-164; the same in the soak without huge pages), which the slope's
    interval reads as slow wander, and a replay's second-half median was all at one point of
    the cycle. With uniform waits of 0.5-1.5 s each sample's place in any cycle of 1 s (or a
    divisor of it) is uniform and independent of the one before."""
    rng = np.random.default_rng(seed)
    while True:
        yield 1.0 + float(rng.uniform(-SAMPLE_JITTER_S, SAMPLE_JITTER_S))


def _sample(node, player, minutes: float, listener: _Listener) -> list[tuple[float, ...]]:
    """(seconds since start, *SERIES in MiB) about every second (``sample_waits``), until
    ``minutes`` pass or a process exits."""
    rows, t0 = [], time.monotonic()
    listener.t0 = nxt = t0
    waits = sample_waits()
    while time.monotonic() - t0 < minutes * 60:
        nxt += next(waits)
        time.sleep(max(0.0, nxt - time.monotonic()))
        if node.poll() is not None or player.poll() is not None:
            raise RuntimeError(f"a process exited early: predictor {node.returncode}, "
                               f"replay {player.returncode}")
        listener.cpu.append((time.monotonic() - t0, *_cpu_jiffies()))
        kids = children(node.pid)  # one /proc scan a sample
        by = _by_process_kb(node.pid, kids=kids)
        rows.append((round(time.monotonic() - t0, 2), sum(by.values()) / 1024,
                     by["node"] / 1024, by.get("model", 0) / 1024,
                     _pss_kb([node.pid, *kids]) / 1024, _held_mib(listener)))
    return rows


def _cpu_jiffies() -> tuple[int, int, int]:
    """(busy, steal, total) jiffies of the whole machine since boot (``/proc/stat``)."""
    user, nice, system, idle, iowait, irq, softirq, steal = map(
        int, Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:9])
    busy = user + nice + system + irq + softirq
    return busy, steal, busy + steal + idle + iowait


def cpu_by_minute(cpu: list[tuple[float, ...]]) -> dict[int, dict[str, float]]:
    """``{minute: {"busy": %, "steal": %}}`` of the machine's CPU time, from ``_cpu_jiffies``
    samples: whether a stretch of the soak met a CPU taken by others (steal: the hypervisor's
    other guests) or kept busy here."""
    out: dict[int, dict[str, float]] = {}
    for minute in sorted({int(t // 60) for t, *_ in cpu}):
        rows = [r for r in cpu if int(r[0] // 60) == minute]
        if len(rows) < 2:
            continue
        d = np.subtract(rows[-1][1:], rows[0][1:])
        if d[2] > 0:
            out[minute] = {"busy": round(100.0 * d[0] / d[2], 1), "steal": round(100.0 * d[1] / d[2], 1)}
    return out


BUDGET_MS = 600.0  # issue #29: t_K camera frame -> the 36th predicted frame published


HAC_LAG_S = 300.0
"""The Newey-West lag of the slope's interval, seconds. The node's memory moves in episodes of
minutes: while the self-evaluation's worker has a backlog it holds the waiting predictions'
frames and its scoring arrays, 60-130 MiB more for 1-3 minutes at a time (session 24's soak and
``/proc/<pid>/smaps``). Samples a second apart are far from independent; an interval that
treats them as independent was 5x too narrow (session 23's quiet soak: +0.87 .. +1.40 i.i.d.,
-0.54 .. +2.81 with this lag)."""


def _hac_se(t: np.ndarray, resid: np.ndarray, lag: int) -> float:
    """Newey-West (Bartlett kernel) standard error of a least-squares slope in ``t``."""
    x = t - t.mean()
    u = x * resid
    var = (u * u).sum()
    for k in range(1, min(lag, len(u) - 1) + 1):
        var += 2.0 * (1.0 - k / (lag + 1.0)) * (u[k:] * u[:-k]).sum()
    return float(np.sqrt(max(var, 0.0)) / (x * x).sum())


def _floor_slope(t_min: np.ndarray, mib: np.ndarray) -> float | None:
    """The slope (MiB/min) of each whole minute's lowest sample: a leak raises the floor, memory
    in flight only lifts the peaks. None with fewer than 5 minutes."""
    minute = np.floor(t_min - t_min[0]).astype(int)
    whole = [m for m in np.unique(minute) if (minute == m).sum() >= 30]
    if len(whole) < 5:
        return None
    lows = [(t_min[minute == m].mean(), mib[minute == m].min()) for m in whole]
    return float(np.polyfit(*np.array(lows).T, 1)[0])


def rss_slope(rss: list[tuple[float, float]], warmup_s: float) -> dict | None:
    """Least-squares RSS slope (MiB/min) of the (finite) samples after ``warmup_s``, with its 95 %
    interval (normal approximation, Newey-West standard error at ``HAC_LAG_S``) and the slope of
    the per-minute floor; None with fewer than 10 samples."""
    pts = np.array([(t, m) for t, m in rss if t >= warmup_s and np.isfinite(m)], float)
    if len(pts) < 10:
        return None
    t_min, mib = pts[:, 0] / 60.0, pts[:, 1]
    slope, icpt = np.polyfit(t_min, mib, 1)
    period_s = float(np.median(np.diff(pts[:, 0])))
    se = _hac_se(t_min, mib - (slope * t_min + icpt), int(round(HAC_LAG_S / period_s)))
    return {"mib_per_min": float(slope), "ci95": [float(slope - 1.96 * se), float(slope + 1.96 * se)],
            "floor_mib_per_min": _floor_slope(t_min, mib),
            "from_s": float(pts[0, 0]), "samples": int(len(pts))}


def _number(text: str):
    try:
        value = float(text)
    except (TypeError, ValueError):
        return text
    return int(value) if value.is_integer() else value


def _slopes(rows, warmup_s: float) -> dict:
    """The slope of every sampled series but the summed RSS (the target's, ``rss_slope``): which
    process grows, and whether the growth is shared pages (RSS) or the process's own (PSS)."""
    t = _column(rows, "t_s")
    out = {name: rss_slope(list(zip(t, _column(rows, name))), warmup_s) for name in SERIES[1:]}
    # the node's process without the self-evaluation's frames: what the rest of it holds
    rest = np.subtract(_column(rows, "node_rss_mib"), _column(rows, "self_eval_mib"))
    out["node_less_self_eval_mib"] = rss_slope(list(zip(t, rest)), warmup_s)
    return out


def _column(rows, name: str) -> list[float]:
    """One column of the sampled rows: ``t_s`` (the first) or one of ``SERIES``."""
    i = 0 if name == "t_s" else SERIES.index(name) + 1
    return [r[i] for r in rows]


def _quantiles(values) -> dict | None:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return None if not len(v) else {"median": float(np.median(v)),
                                    "p90": float(np.percentile(v, 90)), "max": float(v.max())}


def _summary(args, listener, rows, peak_kib, bag) -> dict:
    from dtwm_bags.reader import BagReader

    rss = [(r[0], r[1]) for r in rows]
    with BagReader(bag) as b:
        bag_s = b.duration_s
    lat = np.array(listener.latency)
    mib = np.array([m for _, m in rss])
    first_min = mib[: min(60, len(mib))].mean()
    last_min = mib[-min(60, len(mib)):].mean()
    values = {k: _number(v) for k, v in listener.last_values.items()}
    # revision 2 names (fault/..., window/...) first, then the pre-lifecycle node's
    dropped = {k: v for k, v in values.items() if k.startswith(("fault/dropped/", "dropped/"))}
    return {
        "minutes": args.minutes, "steps": args.steps, "bag_frames": args.frames,
        "params": list(args.param),
        "rss_slope": rss_slope(rss, args.warmup * 60.0), "budget_ms": args.budget_ms,
        "slopes_by_series": _slopes(rows, args.warmup * 60.0),
        "camera_hz": round(args.rate * (args.frames - 1) / bag_s, 3) if bag_s else None,
        "predictions": listener.plans, "latency_ms": _quantiles(lat),
        # where a prediction's latency goes: the median of each stage the node reports
        "stage_median_ms": {k: float(np.median(v)) for k, v in listener.stages.items()},
        "stage_p90_ms": {k: float(np.percentile(v, 90)) for k, v in listener.stages.items()},
        "windows_dropped": values.get("windows_dropped"), "messages_dropped": dropped,
        "window_restarts": values.get("window/restarts", values.get("window_restarts")),
        "windows_emitted": values.get("window/windows_emitted", values.get("windows_emitted")),
        "diagnostic_levels": {["ok", "warn", "error", "stale"][k]: n
                              for k, n in sorted(listener.levels.items())},
        "non_ok_messages": listener.messages[:10],
        "rss_mib": {"first": float(mib[0]), "last": float(mib[-1]), "max": float(mib.max()),
                    "min": float(mib.min()), "mean_first_minute": float(first_min),
                    "mean_last_minute": float(last_min),
                    "growth_last_minus_first_minute": float(last_min - first_min),
                    "peak_vmhwm": peak_kib / 1024, "samples": len(mib)},
        "node_rss_mib": _quantiles(_column(rows, "node_rss_mib")),
        "self_eval_mib": _quantiles(_column(rows, "self_eval_mib")),
        # what the self-evaluation scored and gave up, from its newest status (since start)
        "self_eval_counts": {k: _number(v) for k, v in listener.self_eval.items()
                             if k in ("scored", "frames_matched", "score_cpu_ms") or k.startswith("dropped/")},
        # messages each input stream delivered to the node, since start (the camera's against
        # the replay's rate says whether frames were lost on the way)
        "received": {k: v for k, v in values.items() if k.endswith("/received")},
        # camera frames missing between consecutive stamps (lost before the node), and how
        # many went missing in each minute of the soak where any did: bursts or a steady loss
        "camera_missed_frames": values.get(KEY_MISSED, 0),
        "camera_missed_by_minute": _by_minute(listener.missed, listener.t0),
        "cpu_by_minute": cpu_by_minute(listener.cpu),
        "self_eval_drop_examples": listener.drops,
        # the predictor's Fast DDS profile ("": Fast DDS's defaults; DTWM_DDS_PROFILE= for them)
        "dds_profile": values.get("dds_profile"),
        # frames the middleware reported lost (the camera's message-lost event), since start
        "camera_lost_by_middleware": listener.lost,
    }


def _by_minute(missed: list[tuple[float, int]], t0: float | None) -> dict[int, int]:
    """``{minute since t0: frames missed in it}`` from the cumulative (time, count) steps."""
    out: dict[int, int] = {}
    before = 0
    for t, n in missed:
        minute = int((t - (t0 or t)) // 60)
        out[minute] = out.get(minute, 0) + n - before
        before = n
    return out


def _signed(v: float | None) -> str:
    return "n/a" if v is None else f"{v:+.2f}"


def _report(s: dict) -> str:
    r, lat = s["rss_mib"], s["latency_ms"]
    lines = [
        f"soak {s['minutes']:g} min, camera {s['camera_hz']} Hz (bag of {s['bag_frames']} frames "
        f"on --loop), steps {s['steps'] or 'checkpoint default'}"
        + "".join(f", {p}" for p in s.get("params", [])),
        f"predictions {s['predictions']}; windows emitted {s['windows_emitted']}, dropped "
        f"{s['windows_dropped']}; window restarts (loop passes) {s['window_restarts']}",
        f"messages dropped: {s['messages_dropped'] or 'none'}; diagnostic levels "
        f"{s['diagnostic_levels']}",
        f"predictor's Fast DDS profile: {s.get('dds_profile') or 'none (stock transports)'}",
    ]
    if lat:
        verdict = "within" if lat["p90"] <= s["budget_ms"] else "OVER"
        lines.append(f"latency ms: median {lat['median']:.0f}, p90 {lat['p90']:.0f} ({verdict} "
                     f"the {s['budget_ms']:.0f} ms budget), max {lat['max']:.0f}")
        stages = s.get("stage_median_ms") or {}
        lines.append("stage medians ms: " + ", ".join(f"{k} {v:.0f}" for k, v in stages.items()))
        stages = s.get("stage_p90_ms") or {}
        lines.append("stage p90s ms: " + ", ".join(f"{k} {v:.0f}" for k, v in stages.items()))
    slope = s["rss_slope"]
    if slope:
        lines.append(f"RSS slope after {slope['from_s']:.0f} s: {slope['mib_per_min']:+.2f} "
                     f"MiB/min (95 % {slope['ci95'][0]:+.2f} .. {slope['ci95'][1]:+.2f}, Newey-West "
                     f"{HAC_LAG_S:.0f} s; target < 0.5), {slope['samples']} samples; per-minute "
                     f"floor {_signed(slope['floor_mib_per_min'])}")
        by = {k: v for k, v in (s.get("slopes_by_series") or {}).items() if v}
        lines.append("  by series: " + ", ".join(
            f"{k[:-4]} {v['mib_per_min']:+.2f} ({v['ci95'][0]:+.2f} .. {v['ci95'][1]:+.2f})"
            for k, v in by.items()))
    for key, what in (("node_rss_mib", "node's process RSS"),
                      ("self_eval_mib", "self-evaluation's frames")):
        q = s.get(key)
        if q:
            lines.append(f"{what} MiB: median {q['median']:.0f}, p90 {q['p90']:.0f}, "
                         f"max {q['max']:.0f}")
    received = s.get("received")
    if received:
        lines.append("messages received: " + ", ".join(
            f"{k.removeprefix('window/').removesuffix('/received')} {v:g}"
            for k, v in received.items() if isinstance(v, (int, float))))
    if "camera_missed_frames" in s:
        lines.append(f"camera frames missed (stamp gaps): {s['camera_missed_frames']:g}; by "
                     f"minute {s['camera_missed_by_minute'] or 'none'}; lost by the middleware "
                     f"(message-lost events): {s.get('camera_lost_by_middleware', 0):g}")
        lines.append("machine CPU % by minute (busy/steal): " + ", ".join(
            f"{m}: {c['busy']:.0f}/{c['steal']:.0f}" for m, c in s.get("cpu_by_minute", {}).items()))
    counts = s.get("self_eval_counts")
    if counts:
        lines.append("self-evaluation since start: " + ", ".join(
            f"{k} {v:g}" if isinstance(v, (int, float)) else f"{k} {v}" for k, v in counts.items()))
    lines.append(f"predictor RSS MiB: first {r['first']:.0f}, last {r['last']:.0f}, max "
                 f"{r['max']:.0f} (VmHWM {r['peak_vmhwm']:.0f}); mean first minute "
                 f"{r['mean_first_minute']:.0f}, last minute {r['mean_last_minute']:.0f} "
                 f"(growth {r['growth_last_minus_first_minute']:+.1f}), {r['samples']} samples")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--frames", type=int, default=900,
                    help="frames of the looped episode (900: 30 s; each pass restarts the "
                         "self-evaluation, whose predictions across the loop are dropped)")
    ap.add_argument("--steps", type=int, default=None,
                    help="denoising steps per prediction (default: the checkpoint's)")
    ap.add_argument("--load-wait", type=float, default=8.0, help="seconds for the model load")
    ap.add_argument("--out", type=Path, default=None, help="folder for summary.json / rss.csv")
    ap.add_argument("--warmup", type=float, default=None,
                    help="minutes excluded from the RSS slope (default: a third, at most 5)")
    ap.add_argument("--budget-ms", type=float, default=BUDGET_MS, help="latency budget (p90)")
    ap.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                    help="a predictor parameter (repeatable), e.g. -p self_evaluation:=false")
    ap.add_argument("--rate", type=float, default=1.0,
                    help="replay rate (2 = a flood: every stream at twice its recorded rate)")
    args = ap.parse_args(argv)
    for param in args.param:
        if ":=" not in param:
            ap.error(f"--param {param!r}: expected NAME:=VALUE")
    if args.warmup is None:
        args.warmup = min(5.0, args.minutes / 3)
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from dtwm_ros.spin import BackgroundSpin

    bag = _make_bag(args.frames)
    py = sys.executable
    extra = ["-p", f"num_inference_steps:={args.steps}"] if args.steps else []
    for param in args.param:
        extra += ["-p", param]
    node = subprocess.Popen([py, "-m", "dtwm_ros.predictor_node", "--ros-args", *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init(args=[])  # not sys.argv: its -p NAME:=VALUE are the predictor's
    me = rclpy.create_node("dtwm_soak_listener")
    listener = _Listener(me)
    ex = SingleThreadedExecutor()
    ex.add_node(me)
    spinner = BackgroundSpin(ex)
    time.sleep(args.load_wait)
    player = subprocess.Popen([py, "-m", "dtwm_ros.replay_node", str(bag), "--loop",
                               "--rate", str(args.rate)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t_first = _wait_first_prediction(listener, node, timeout=180.0)
        plans0 = listener.plans
        rows = _sample(node, player, args.minutes, listener)
        plans = listener.plans - plans0
        peak = _tree_kb(node.pid, "VmHWM")  # the sum of each process's own peak
    finally:
        for proc in (player, node):
            proc.terminate()
            proc.wait(30)
        spinner.stop()
        me.destroy_node()
        rclpy.try_shutdown()
    summary = _summary(args, listener, rows, peak, bag)
    summary["predictions"] = plans  # during the measured minutes (the warm-up one excluded)
    summary["seconds_to_first_prediction"] = round(t_first, 1)
    text = _report(summary)
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        (args.out / "rss.csv").write_text(",".join(("t_s",) + SERIES) + "\n" + "".join(
            f"{r[0]:.2f}," + ",".join(f"{v:.1f}" for v in r[1:]) + "\n" for r in rows))
        (args.out / "summary.md").write_text(
            f"# Node soak\n\n`python benchmarks/node_soak.py --minutes {args.minutes:g} --frames "
            f"{args.frames} --rate {args.rate:g}{''.join(' -p ' + p for p in args.param)} --out "
            f"{args.out}`\n\n```\n{text}\n```\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

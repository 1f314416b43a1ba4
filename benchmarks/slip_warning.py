"""The slip and release warning as a detector (issue #30), scored on every published warning.

    .venv/bin/python benchmarks/slip_warning.py --episodes 6 --frames 600 --out docs/results/slip_warning/online
    .venv/bin/python benchmarks/slip_warning.py --mode offline --episodes 200 --out docs/results/slip_warning/offline

``online`` (default), through topics only, with ``online_vs_trivial.py``'s machinery: a fresh
synthetic corpus (seed 1; the bundled warning was fitted on seed 0) -> one bag per episode ->
the predictor executable (its checkpoint's warning) -> every planner message recorded here.
Each published warning (one per hand and prediction, stamped t_K) is scored against the
episode's ground-truth let-gos (the world's recorded events, ``dtwm_data.slip_warning.events_of``
of the re-simulated episode: the world is a pure function of its seed). The two baselines are
computed on the same observed window (frame K = the camera frame stamped t_K, read from the same episode): the same
detector without touch (the vision-only twin in the checkpoint) and the contact-bit rule (warn
whenever in contact). The touch warning is recomputed offline on that window too, and how far
it is from the published one is printed (how faithful the offline window is to the node's).

``offline``: the same scoring on every window (every ``--stride`` frames) of the held-out
episodes, with no node: many more windows, so tighter intervals; no ROS needed. ``corpus``:
the same on recorded episode folders (``--corpus``, e.g. EgoTouch), the events read from the
contact series as the paper's appendix does (a let-go = contact lost for 3 frames; no slip is
known there, so only releases are scored), or with ``--events recorded`` from the
``synth_events.json`` that ``dtwm synth`` writes per episode.

For each event kind (slip, release) and horizon (0.5 s, 1.0 s), per detector: ROC AUC over the
warnings; precision and recall at the detector's operating threshold (chosen on its fit
corpus's held-out episodes, stored in the checkpoint; the rule's is the bit); the median lead
time of true alarms (per event, its time minus the earliest alarm whose horizon held it); false
alarms per minute (runs of consecutive alarmed warnings of a hand none of which had an event in
its horizon, both hands, per minute of scored episode time). 95% intervals: cluster bootstrap
over episodes, the same draws for every detector, so the AUC differences are clip-paired.
Subsets: every hand-window (``all``) and the hands in contact at K (``holding``, where the
contact bit says nothing).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dtwm_data import keys
from dtwm_data.contact_stats import weighted_auc
from dtwm_data.slip_warning import (
    OUTPUTS,
    RELEASE,
    SLIP,
    TOUCH,
    VISION,
    WARN_HORIZONS_S,
    contact_rule,
    content_events,
    events_of,
    load_slip_warning,
)
from dtwm_data.synth_events import WORLD_VERSION

DETECTORS = (TOUCH, VISION, "contact_bit")
KINDS = (SLIP, RELEASE)
SUBSETS = ("all", "holding")
EPS_S = 1e-6
TTE_HORIZON_S = 2.0


# ------------------------------------------------------------------------------ scoring
@dataclass
class Warnings:
    """One row per published warning (a hand at one t_K)."""

    episode: np.ndarray
    """(n,) episode id of the row (the bootstrap cluster)."""
    hand: np.ndarray
    """(n,) 0 left, 1 right."""
    t: np.ndarray
    """(n,) seconds of t_K from the episode's start (the events' clock)."""
    in_contact: np.ndarray
    """(n,) bool contact at t_K."""
    scores: dict
    """detector -> (n, 5) ``OUTPUTS`` (NaN unknown)."""

    def subset(self, rows: np.ndarray) -> "Warnings":
        return Warnings(self.episode[rows], self.hand[rows], self.t[rows], self.in_contact[rows],
                        {k: v[rows] for k, v in self.scores.items()})


def output_column(kind: str, horizon: float) -> int:
    """Column of ``OUTPUTS`` holding P(kind within horizon)."""
    return OUTPUTS.index(f"{kind}_p_{horizon}s")


def _event_times(events: dict, episode, hand: int, kind: str) -> np.ndarray | None:
    """Sorted event seconds of one hand; None when slips are unknown (EgoTouch)."""
    ev = events.get((episode, hand), [])
    if kind == SLIP and any(s is None for _, s in ev):
        return None
    return np.array(sorted(t for t, s in ev if kind == RELEASE or s), np.float64)


def event_labels(w: Warnings, events: dict, kind: str, horizon: float) -> np.ndarray:
    """(n,) 1.0 when an event of ``kind`` falls in (t, t + horizon], else 0.0; NaN unknown.
    ``events``: (episode, hand) -> [(seconds, slip flag or None), ...]."""
    out = np.zeros(len(w.t))
    for key in set(zip(w.episode.tolist(), w.hand.tolist())):
        rows = (w.episode == key[0]) & (w.hand == key[1])
        times = _event_times(events, key[0], key[1], kind)
        if times is None:
            out[rows] = np.nan
            continue
        d = times[None, :] - w.t[rows][:, None]  # (r, E)
        out[rows] = ((d > EPS_S) & (d <= horizon + EPS_S)).any(1)
    return out


def event_leads(w: Warnings, events: dict, kind: str, horizon: float, alarm: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Per event that some warning could have foreseen (a warning within its horizon before
    it): (episode ids, lead seconds = event time - earliest alarmed such warning, NaN when no
    such warning alarmed)."""
    eps, leads = [], []
    for key in sorted(set(zip(w.episode.tolist(), w.hand.tolist())), key=str):
        rows = np.flatnonzero((w.episode == key[0]) & (w.hand == key[1]))
        times = _event_times(events, key[0], key[1], kind)
        for te in ([] if times is None else times):
            d = te - w.t[rows]
            cover = rows[(d > EPS_S) & (d <= horizon + EPS_S)]
            if cover.size == 0:
                continue
            hit = cover[alarm[cover]]
            eps.append(key[0])
            leads.append(te - w.t[hit].min() if hit.size else np.nan)
    return np.array(eps, dtype=object), np.array(leads, np.float64)


def false_alarm_starts(w: Warnings, alarm: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n,) bool: the first warning of each *false alarm*, a maximal run of consecutive alarmed
    warnings of one hand none of which had an event in its horizon. Counting runs, not
    warnings, makes the rate independent of how often warnings are published."""
    out = np.zeros(len(w.t), bool)
    for key in set(zip(w.episode.tolist(), w.hand.tolist())):
        rows = np.flatnonzero((w.episode == key[0]) & (w.hand == key[1]))
        rows = rows[np.argsort(w.t[rows], kind="stable")]
        a, hit = alarm[rows], y[rows] > 0.5
        start = a & ~np.r_[False, a[:-1]]
        run = np.cumsum(start) * a  # run number of each alarmed row, 0 elsewhere
        true_runs = set(run[a & hit].tolist())
        out[rows[start & ~np.isin(run, list(true_runs))]] = True
    return out


def scored_minutes(w: Warnings) -> dict:
    """episode -> minutes the warnings cover: warnings per hand x their median spacing."""
    out = {}
    for ep in set(w.episode.tolist()):
        t = np.unique(w.t[w.episode == ep])
        step = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        out[ep] = t.size * step / 60.0
    return out


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(m,) values, (B, m) weights -> (B,) weighted medians (NaN when all weight is 0)."""
    if values.size == 0:
        return np.full(weights.shape[0], np.nan)
    order = np.argsort(values)
    v, wt = values[order], weights[:, order]
    cum = np.cumsum(wt, 1)
    total = cum[:, -1:]
    idx = np.argmax(cum >= total / 2.0, axis=1)
    return np.where(total[:, 0] > 0, v[idx], np.nan)


def detector_figures(score: np.ndarray, alarm: np.ndarray, y: np.ndarray, row_ep: np.ndarray,
                     ev_ep: np.ndarray, lead: np.ndarray, false_start: np.ndarray, minutes: dict,
                     ep_weights: np.ndarray, ep_index: dict) -> dict[str, np.ndarray]:
    """Every figure of one detector under each row of ``ep_weights`` (B, E) episode weights
    (ones for the point estimate, bootstrap counts for the intervals)."""
    wr = ep_weights[:, [ep_index[e] for e in row_ep]]  # (B, n)
    yb, ab = y.astype(bool), alarm.astype(bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        tp, fp = wr @ (ab & yb), wr @ (ab & ~yb)
        mins = ep_weights @ np.array([minutes[e] for e in ep_index])
        we = ep_weights[:, [ep_index[e] for e in ev_ep]] if len(ev_ep) else np.zeros((len(wr), 0))
        found = np.isfinite(lead)
        return {"auc": weighted_auc(score, yb, wr), "precision": tp / (tp + fp),
                "recall": tp / (wr @ yb), "median_lead_s": _weighted_median(lead[found], we[:, found]),
                "detected": (we @ found) / we.sum(1), "false_alarms_per_min": (wr @ false_start) / mins,
                "alarms": tp + fp}


def _interval(draws: np.ndarray) -> list[float]:
    d = draws[np.isfinite(draws)]
    return [float(np.quantile(d, 0.025)), float(np.quantile(d, 0.975))] if d.size else [float("nan")] * 2


def score_warnings(w: Warnings, events: dict, thresholds: dict, n_boot: int = 2000,
                   seed: int = 0) -> dict:
    """All figures: kind -> horizon -> detector figures with intervals, and the touch
    detector's paired AUC / lead differences against each baseline.
    ``thresholds``: detector -> OUTPUTS name -> operating threshold."""
    episodes = sorted(set(w.episode.tolist()), key=str)
    ep_index = {e: i for i, e in enumerate(episodes)}
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(episodes), size=(n_boot, len(episodes)))
    boot = np.zeros((n_boot, len(episodes)))
    np.add.at(boot, (np.arange(n_boot)[:, None], draws), 1.0)
    weights = np.vstack([np.ones((1, len(episodes))), boot])  # row 0: the point estimate
    minutes = scored_minutes(w)
    out: dict = {"n_warnings": int(len(w.t)), "n_episodes": len(episodes),
                 "minutes": float(sum(minutes.values()))}
    for kind in KINDS:
        for h in WARN_HORIZONS_S:
            y = event_labels(w, events, kind, h)
            known = np.isfinite(y)
            if not np.nansum(y):  # nothing to foresee: unknown (EgoTouch slips) or no event
                continue
            ws, y = w.subset(known), y[known]
            col, cell = output_column(kind, h), {"n": int(y.size), "positives": int(y.sum())}
            figs = {}
            for det in DETECTORS:
                score = np.nan_to_num(ws.scores[det][:, col], nan=-1.0)
                thr = thresholds.get(det, {}).get(OUTPUTS[col], 0.5)
                alarm = score >= thr
                ev_ep, lead = event_leads(ws, events, kind, h, alarm)
                figs[det] = detector_figures(score, alarm, y, ws.episode, ev_ep, lead,
                                             false_alarm_starts(ws, alarm, y), minutes, weights, ep_index)
                cell[det] = {name: float(v[0]) for name, v in figs[det].items()}
                cell[det].update({f"{name}_ci": _interval(v[1:]) for name, v in figs[det].items()
                                  if name != "alarms"})
                cell[det]["threshold"] = float(thr)
                cell[det]["events"] = int(len(lead))
            for base in DETECTORS[1:]:
                for name in ("auc", "median_lead_s", "precision"):
                    diff = figs[TOUCH][name] - figs[base][name]
                    cell[f"{TOUCH}_minus_{base}"] = {**cell.get(f"{TOUCH}_minus_{base}", {}),
                                                     name: float(diff[0]), f"{name}_ci": _interval(diff[1:])}
            out.setdefault(kind, {})[str(h)] = cell
    return out


def done_criteria(figs: dict) -> dict[str, bool]:
    """Issue #30's bar on the ``all`` subset: AUC interval of touch - vision above 0 for slip
    and release at 0.5 s; touch's median lead >= 200 ms at a precision >= 0.8 there."""
    out = {}
    for kind in KINDS:
        cell = figs.get(kind, {}).get("0.5")
        if cell is None:
            continue
        d = cell[f"{TOUCH}_minus_{VISION}"]
        out[f"{kind} 0.5 s: touch - vision AUC interval above 0"] = d["auc_ci"][0] > 0
        t = cell[TOUCH]
        out[f"{kind} 0.5 s: touch median lead >= 0.2 s at precision >= 0.8"] = bool(
            t["precision"] >= 0.8 and t["median_lead_s"] >= 0.2)
    return out


# --------------------------------------------------------------------------- the rows
def _baseline_scores(samples, models: dict) -> dict:
    """Detector -> (n, 5) scores of ``slip_fit.WarningSamples`` rows."""
    return {TOUCH: models[TOUCH].warn(samples.touch, samples.vision),
            VISION: models[VISION].warn(None, samples.vision),
            "contact_bit": contact_rule(samples.in_contact)}


def _as_warnings(samples, scores: dict, t: np.ndarray) -> Warnings:
    return Warnings(samples.episode, samples.hand, t, samples.in_contact.astype(bool), scores)


def episode_events(content, fps: float = keys.FPS) -> dict:
    """(episode, hand) -> [(seconds from the start, slip flag), ...] of a simulated episode."""
    lets = content_events(content)
    return {(content.plan.index, h): [(e.frame / fps, e.slip) for e in lets[hand]]
            for h, hand in enumerate(keys.HANDS)}


def offline_rows(config, models: dict, stride: int) -> tuple[Warnings, dict]:
    """Every window of the held-out synthetic corpus ``config`` (a ``SynthConfig``)."""
    from dtwm_data.slip_fit import synthetic_content_samples
    from dtwm_data.synth import plan_corpus, simulate_episode

    parts, events = [], {}
    for plan in plan_corpus(config):
        content = simulate_episode(plan, config)
        s = synthetic_content_samples(content, stride)
        if s is None:
            continue
        events.update(episode_events(content))
        parts.append(_as_warnings(s, _baseline_scores(s, models), s.frame / keys.FPS))
    return _concat(parts), events


def corpus_rows(folders: list[Path], models: dict, stride: int,
                recorded: bool = False) -> tuple[Warnings, dict]:
    """Every window of recorded episode folders (EgoTouch, or a synthetic corpus read as one).
    By default the events are the let-gos of the contact series (``events_from_contact``, as the
    paper's appendix reads releases), whose cause is unknown, so only releases are scored; with
    ``recorded`` they are the world's events ``dtwm synth`` wrote into each folder
    (``synth_events.read_episode_events`` -> ``events_of``), slips included."""
    from dtwm_data.channels import pressure_contact
    from dtwm_data.episode import read_episode
    from dtwm_data.slip_fit import episode_samples, window_ends
    from dtwm_data.slip_warning import events_from_contact
    from dtwm_data.synth_events import read_episode_events

    parts, events = [], {}
    for folder in folders:
        ep = read_episode(folder, check_video=False, load_raw=False, require_video=False)
        ends = window_ends(ep.num_frames, stride)
        if ends.size == 0:
            continue
        if recorded:
            records = read_episode_events(folder)  # names the file when absent or malformed
            lets = {hand: events_of(records, hand) for hand in keys.HANDS}
        else:
            contact = pressure_contact(ep.pressure).in_contact  # (T, 2)
            lets = {hand: events_from_contact(contact[:, h]) for h, hand in enumerate(keys.HANDS)}
        s = episode_samples(ep.pressure, ep.joints, ep.joints_valid, lets, str(folder), ends)
        t0 = ep.ts[0]
        events.update({(str(folder), h): [(ep.ts[e.frame] - t0, e.slip) for e in lets[hand]]
                       for h, hand in enumerate(keys.HANDS)})
        parts.append(_as_warnings(s, _baseline_scores(s, models), ep.ts[s.frame] - t0))
    return _concat(parts), events


def _concat(parts: list[Warnings]) -> Warnings:
    if not parts:
        raise ValueError("no warnings to score")
    return Warnings(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("episode", "hand", "t", "in_contact")),
                    {d: np.concatenate([p.scores[d] for p in parts]) for d in parts[0].scores})


def save_rows(out: Path, w: Warnings, events: dict) -> None:
    """An online run's scored rows and events (``warnings.npz``, ``events.json``), read back by
    ``slip_warning_points.load_run``."""
    np.savez_compressed(out / "warnings.npz", episode=w.episode.astype(str), hand=w.hand,
                        t=w.t, in_contact=w.in_contact, **{f"score_{d}": v for d, v in w.scores.items()})
    (out / "events.json").write_text(json.dumps(
        [[str(e), h, ev] for (e, h), ev in sorted(events.items(), key=str)]) + "\n")


def published_scores(planner) -> np.ndarray:
    """(2, 5) OUTPUTS per hand of a decoded planner message (``PlannerPrediction``)."""
    from dtwm_msg_adapters.prediction import WARNING_CHANNELS

    return np.stack([getattr(planner, f) for f in WARNING_CHANNELS.values()], 1)


MOTION_NAMES = ("shift_15", "shift_30", "drop_15", "drop_30", "visible_15", "visible_30")
"""World-model features of a hand: how far its predicted centroid moves from the observed one
by predicted frame 15 / 30 (normalised image units), how far down, and whether it is visible."""


def predicted_motion(planner) -> np.ndarray:
    """(2, 6) ``MOTION_NAMES`` per hand from a decoded planner message (0 where unknown)."""
    out = np.zeros((2, len(MOTION_NAMES)))
    if planner.visible is None or planner.observed_visible is None:
        return out
    for h in (0, 1):
        for j, f in enumerate((15, 30)):
            i = min(f, planner.num_frames) - 1
            d = planner.centroids[i, h] - planner.observed_centroids[h]
            if np.isfinite(d).all():
                out[h, j], out[h, 2 + j] = np.linalg.norm(d), d[0]
            out[h, 4 + j] = float(planner.visible[i, h])
    return out


def motion_gain(w: Warnings, motion: np.ndarray, events: dict, n_boot: int, seed: int = 0) -> dict:
    """Does the world model's predicted hand motion add to a detector? Per detector and 0.5 s
    kind: out-of-fold AUC (logistic, GroupKFold over episodes) of the detector's logit alone
    and with the motion features, and the paired gain with a bootstrap interval."""
    from dtwm_data.contact_stats import episode_bootstrap_weights, grouped_oof_proba

    out = {}
    groups = np.array([str(e) for e in w.episode])
    rng = np.random.default_rng(seed)
    for kind in KINDS:
        y = event_labels(w, events, kind, 0.5)
        if not np.isfinite(y).all() or y.all() or not y.any() or len(set(groups)) < 3:
            continue
        for det in (TOUCH, VISION):
            p = np.clip(np.nan_to_num(w.scores[det][:, output_column(kind, 0.5)], nan=0.0), 1e-4, 1 - 1e-4)
            logit = np.log(p / (1 - p))[:, None]
            base = grouped_oof_proba(logit, y.astype(int), groups, n_splits=min(5, len(set(groups))))
            both = grouped_oof_proba(np.concatenate([logit, motion], 1), y.astype(int), groups,
                                     n_splits=min(5, len(set(groups))))
            ones = np.ones((1, y.size))
            a0, a1 = (float(weighted_auc(v, y, ones)[0]) for v in (base, both))
            gain = np.concatenate([weighted_auc(both, y, wt) - weighted_auc(base, y, wt)
                                   for wt in episode_bootstrap_weights(groups, n_boot, rng)])
            out[f"{kind}_0.5/{det}"] = {"auc_alone": a0, "auc_with_motion": a1, "gain": a1 - a0,
                                        "gain_ci": _interval(gain)}
    return out


def online_rows(recorded: list, content, models: dict) -> tuple[Warnings | None, dict]:
    """Warnings the node published for one episode (``RecordedPrediction``s), the baselines on
    the same windows, and how far the offline touch warning is from the published one."""
    from dtwm_data.slip_fit import LONGEST, synthetic_content_samples
    from dtwm_data.slip_warning import horizon_frames

    ts, T = content.ts, content.plan.num_frames
    ks, pubs, motion, gaps = [], [], [], []
    for rec in recorded:
        k = int(np.argmin(np.abs(ts - rec.t_k_ns / 1e9)))
        if keys.OBSERVED_K <= k < T - horizon_frames(LONGEST) - 1 and rec.planner is not None:
            ks.append(k)
            pubs.append(published_scores(rec.planner))
            motion.append(predicted_motion(rec.planner))
            gaps.append(np.asarray(getattr(rec.planner, "pressure_missing", np.zeros(2))) > 0)
    if not ks:
        return None, {}
    s = synthetic_content_samples(content, 1)
    pos = {(int(f), int(h)): i for i, (f, h) in enumerate(zip(s.frame, s.hand))}
    rows = np.array([pos[(k, h)] for h in (0, 1) for k in ks])
    s = s.subset(rows)
    scores = _baseline_scores(s, models)
    offline_touch = scores[TOUCH]
    scores[TOUCH] = np.concatenate([np.stack([p[h] for p in pubs]) for h in (0, 1)])
    scores["touch_offline"] = offline_touch  # kept beside the published one (saved, not scored)
    gap = np.abs(offline_touch - scores[TOUCH])[:, :4].max(1)
    missing = np.concatenate([np.array([g[h] for g in gaps]) for h in (0, 1)])
    clean = gap[~missing]
    agree = {"max_abs_diff": float(np.nanmax(gap)), "median_abs_diff": float(np.nanmedian(gap)),
             "windows_missing_pressure": int(missing.sum()),
             "max_abs_diff_complete_windows": float(np.nanmax(clean)) if clean.size else float("nan"),
             "unknown_published": int(np.isnan(scores[TOUCH][:, 0]).sum()),
             "motion": np.concatenate([np.stack([m[h] for m in motion]) for h in (0, 1)])}
    return _as_warnings(s, scores, (ts[s.frame] - ts[0])), agree


def _content_events_at_ts(content) -> dict:
    """Events on the episode's own clock (seconds from its first stamp), for online rows."""
    ts, lets = content.ts, content_events(content)
    return {(content.plan.index, h): [(ts[e.frame] - ts[0], e.slip) for e in lets[hand]]
            for h, hand in enumerate(keys.HANDS)}


def run_online(args, models: dict) -> tuple[Warnings, dict, dict]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from dtwm_data.synth import SynthConfig, plan_corpus, simulate_episode
    from dtwm_ros.prediction_recorder import PredictionRecorder
    from dtwm_ros.spin import BackgroundSpin

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from online_vs_trivial import _alive, make_bags, play, start_predictor, stop_process, wait_until_loaded

    timeout = args.timeout
    if timeout is None:  # a fixed default cut long runs off mid-way (30 episodes at rate 0.25)
        timeout = 600.0 + 2 * args.episodes * (args.frames / keys.FPS / args.rate + args.settle)
    deadline = time.monotonic() + timeout
    config = SynthConfig(episodes=args.episodes, seed=args.seed, frames=(args.frames, args.frames), video=False)
    parts, events, agreement, motion, node = [], {}, [], [], None
    with tempfile.TemporaryDirectory(prefix="dtwm_slip_") as tmp:
        work = Path(args.work or tmp)
        bags = make_bags(work, args.episodes, args.frames, args.seed)
        rclpy.init()
        recorder = PredictionRecorder("dtwm_slip_benchmark", keep_frames=False)
        executor = SingleThreadedExecutor()
        executor.add_node(recorder)
        spinner = BackgroundSpin(executor)
        try:
            log = work / "predictor.log"
            node = start_predictor(args.checkpoint, args.prediction_period, log)
            wait_until_loaded(recorder, node, log, deadline)
            for plan, (_, bag) in zip(plan_corpus(config), bags):
                done = play(bag, recorder, deadline, args.settle, args.rate)
                _alive(node, log)
                content = simulate_episode(plan, config)
                w, agree = online_rows(done, content, models)
                said = {k: v for k, v in agree.items() if k != "motion"}
                print(f"{bag.name}: {len(done)} predictions, {0 if w is None else len(w.t) // 2} scored; "
                      f"offline vs published touch warning {said}", flush=True)
                if w is not None:
                    parts.append(w)
                    motion.append(agree.pop("motion"))
                    agreement.append(agree)
                    events.update(_content_events_at_ts(content))
        finally:
            stop_process(node, timeout=10)
            spinner.stop()
            recorder.destroy_node()
            rclpy.try_shutdown()
    w = _concat(parts)
    return w, events, {"agreement": agreement,
                       "world_model_motion": motion_gain(w, np.concatenate(motion), events, args.n_boot)}


# ------------------------------------------------------------------------------ report
def _fmt(v: float, ci=None, spec: str = ".3f") -> str:
    if v is None or not np.isfinite(v):
        return "n/a"
    s = f"{v:{spec}}"
    return s + (f" [{ci[0]:{spec}}, {ci[1]:{spec}}]" if ci and np.all(np.isfinite(ci)) else "")


def report(result: dict) -> str:
    """Markdown tables of :func:`score_warnings` per subset."""
    lines = []
    for subset, figs in result["subsets"].items():
        lines += [f"### {subset}: {figs['n_warnings']} hand-warnings, {figs['n_episodes']} episodes, "
                  f"{figs['minutes']:.1f} min", "",
                  "| event | horizon | detector | AUC [95% CI] | threshold | precision [95% CI] | recall | "
                  "median lead s [95% CI] | events foreseen | false alarms / min |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for kind in KINDS:
            for h, cell in figs.get(kind, {}).items():
                for det in DETECTORS:
                    c = cell[det]
                    lines.append(f"| {kind} | {h} s | {det} | {_fmt(c['auc'], c['auc_ci'])} | "
                                 f"{c['threshold']:.3f} | {_fmt(c['precision'], c.get('precision_ci'))} | "
                                 f"{_fmt(c['recall'])} | "
                                 f"{_fmt(c['median_lead_s'], c['median_lead_s_ci'], '.2f')} | "
                                 f"{_fmt(c['detected'], spec='.2f')} of {c['events']} | "
                                 f"{_fmt(c['false_alarms_per_min'], spec='.2f')} |")
                for base in DETECTORS[1:]:
                    d = cell[f"{TOUCH}_minus_{base}"]
                    lines.append(f"| {kind} | {h} s | touch - {base} | {_fmt(d['auc'], d['auc_ci'], '+.3f')} | "
                                 f" | {_fmt(d['precision'], d['precision_ci'], '+.3f')} | | "
                                 f"{_fmt(d['median_lead_s'], d['median_lead_s_ci'], '+.2f')} | | |")
        lines.append("")
    return "\n".join(lines)


def motion_report(result: dict) -> str:
    """The online extras: offline-vs-published agreement and the world-model motion gain."""
    agree = result["agreement"]
    clean = [a["max_abs_diff_complete_windows"] for a in agree]
    lines = [f"Published touch warning vs the same detector on the episode's own window: max |diff| "
             f"{max(a['max_abs_diff'] for a in agree):.3f} over {len(agree)} episodes, "
             f"{np.nanmax(clean) if np.isfinite(clean).any() else float('nan'):.3f} over the windows "
             f"the node had every pressure reading of ({sum(a['windows_missing_pressure'] for a in agree)} "
             "hand-windows lacked some: the node fills them with zeros; it also gap-fills the "
             "joints inside its window).", "",
             "| detector, 0.5 s | AUC alone (out-of-fold) | with predicted hand motion | gain [95% CI] |",
             "|---|---|---|---|"]
    for name, m in result["world_model_motion"].items():
        lines.append(f"| {name} | {m['auc_alone']:.3f} | {m['auc_with_motion']:.3f} | "
                     f"{_fmt(m['gain'], m['gain_ci'], '+.3f')} |")
    return "\n".join(lines) + "\n"


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mode", choices=("online", "offline", "corpus"), default="online",
                   help="corpus: the episode folders of --corpus (releases from the contact series)")
    p.add_argument("--corpus", type=Path, nargs="*", default=[], help="corpus mode: episode folders")
    p.add_argument("--events", choices=("contact", "recorded"), default="contact",
                   help="corpus mode: let-gos of the contact series, or the synth_events.json "
                        "events `dtwm synth` wrote (slips included)")
    p.add_argument("--checkpoint", default="", help="checkpoint folder (default: bundled)")
    p.add_argument("--episodes", type=int, default=6, help="held-out synthetic episodes")
    p.add_argument("--frames", type=int, default=600, help="frames per episode (online)")
    p.add_argument("--seed", type=int, default=1, help="corpus seed (the bundled warning: fitted on 0)")
    p.add_argument("--stride", type=int, default=3, help="offline: frames between scored windows")
    p.add_argument("--prediction-period", type=float, default=0.5, help="online: node parameter (s)")
    p.add_argument("--rate", type=float, default=1.0,
                   help="online: replay speed; < 1 gives a slow CPU time to predict every period")
    p.add_argument("--settle", type=float, default=15.0, help="online: quiet seconds after a bag")
    p.add_argument("--timeout", type=float, default=None,
                   help="online: seconds for the whole run (default: twice the bags' replay and "
                        "settle time, plus 10 min for the model load)")
    p.add_argument("--work", type=Path, default=None, help="online: corpus / bag folder")
    p.add_argument("--n-boot", type=int, default=2000)
    p.add_argument("--out", type=Path, default=None, help="write summary.json and summary.md here")
    return p.parse_args(argv)


def load_models(checkpoint: str) -> dict:
    from dtwm_model.checkpoint import bundled_checkpoint

    folder = Path(checkpoint) if checkpoint else bundled_checkpoint()
    models = {}
    for inputs in (TOUCH, VISION):
        model, err = load_slip_warning(folder, inputs)
        if model is None:
            raise SystemExit(f"slip warning: {err}")
        models[inputs] = model
    return models


def main(argv=None) -> int:
    from dtwm_data.synth import SynthConfig

    args = parse_args(argv)
    models = load_models(args.checkpoint)
    t0 = time.perf_counter()
    extra = {}
    if args.mode == "offline":
        w, events = offline_rows(SynthConfig(episodes=args.episodes, seed=args.seed, video=False),
                                 models, args.stride)
    elif args.mode == "corpus":
        w, events = corpus_rows(list(args.corpus), models, args.stride, args.events == "recorded")
    else:
        w, events, extra = run_online(args, models)
    thresholds = {d: models[d].thresholds for d in (TOUCH, VISION)}
    result = {"mode": args.mode, "seed": args.seed, "episodes": args.episodes,
              "checkpoint": args.checkpoint or "bundled", "thresholds": thresholds,
              "world": f"synthetic world v{WORLD_VERSION} (data/synth_events.py)",
              "subsets": {"all": score_warnings(w, events, thresholds, args.n_boot),
                          "holding": score_warnings(w.subset(w.in_contact), events, thresholds, args.n_boot)},
              **extra}
    result["done_criteria"] = done_criteria(result["subsets"]["all"])
    result["seconds"] = round(time.perf_counter() - t0, 1)
    text = report(result)
    if "world_model_motion" in result:
        text += "\n" + motion_report(result)
    print(text)
    for name, ok in result["done_criteria"].items():
        print(f"  {'met' if ok else 'NOT met'}: {name}")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "summary.json").write_text(json.dumps(result, indent=1, default=str) + "\n")
        cmd = "python benchmarks/slip_warning.py " + " ".join(sys.argv[1:] if argv is None else argv)
        (args.out / "summary.md").write_text(f"`{cmd}`\n\n{text}\n")
        if args.mode == "online":  # the scored rows, so the warnings can be rescored offline
            save_rows(args.out, w, events)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The synthetic corpus: layout and keys of every file, raw -> grid consistency through the
corpus maps, joints on the drawn gloves, missing detections, sessions, determinism, and the
planted contact effect measured with the paper's definitions."""

from __future__ import annotations

import json
import re
from datetime import datetime, timezone
from pathlib import Path

import cv2
import numpy as np
import pytest

from dtwm_data import keys, maps, synth, synth_events, synth_world
from dtwm_data.skeleton import Pinhole

FOLDER_RE = re.compile(r"^\d{8}_\d{6}_\d{3}$")
# FORMAT.md's flexion channels, written out independently of the code under test.
FLEXION_RAW = {"left": set(range(211, 223)) | {208, 209, 210},
               "right": set(range(33, 45)) | {45, 46, 47}}


def _episodes(root: Path) -> list[Path]:
    eps = [p for p in root.glob("*/*/*") if p.is_dir() and p.parent.name != "metadata"]
    return sorted(eps, key=lambda p: p.name)


def _rows(path: Path) -> list:
    return [json.loads(line) for line in path.read_text().splitlines()]


def _start_s(p: Path) -> float:
    day, clock, ms = p.name.split("_")
    t = datetime.strptime(day + clock, "%Y%m%d%H%M%S").replace(tzinfo=timezone.utc)  # as written
    return t.timestamp() + int(ms) / 1000.0


def _video_frames(path: Path, step: int = 1) -> np.ndarray:
    """(T // step, H, W, 3) BGR frames 0, step, 2 step, ... of a video."""
    cap = cv2.VideoCapture(str(path))
    frames, i = [], 0
    while cap.grab():
        if i % step == 0:
            frames.append(cap.retrieve()[1])
        i += 1
    cap.release()
    return np.stack(frames)


# ------------------------------------------------------------------------------ layout
def test_layout_scenes_tasks_and_metadata(synth_corpus):
    eps = _episodes(synth_corpus)
    assert len(eps) == 6
    split = json.loads((synth_corpus / keys.SPLIT_FILE).read_text())
    assert set(split) == {"train", "val", "test_seen", "test_unseen"}
    for entry in sum(split.values(), []):
        scene, task, name = entry.split("/")[-3:]
        assert scene in keys.SCENES and name == "traj.hdf5"
        assert (synth_corpus / scene / task).is_dir()
    assert (synth_corpus / "Home" / "metadata").is_dir()
    assert not (synth_corpus / "Home" / "metadata" / keys.JQ_PRESSURE).exists()
    assert len({p.parent.parent.name for p in eps}) >= 2
    for ep in eps:
        assert FOLDER_RE.match(ep.name), ep
        assert ep.parent.parent.name in keys.SCENES
        assert re.fullmatch(r"[a-z]+(_[a-z]+)+", ep.parent.name), ep.parent.name
        for name in (keys.CHEST_VIDEO, keys.LEFT_WRIST_VIDEO, keys.RIGHT_WRIST_VIDEO,
                     keys.JQ_PRESSURE, keys.PRESSURE_GRIDS, keys.WILOR_HANDS, keys.VIVE_POSES,
                     synth.MANUAL_CONTACT, synth_events.EVENTS_FILE):
            assert (ep / name).is_file(), ep / name
    hamer = [(ep / keys.HAMER_HANDS).is_file() for ep in eps]
    assert not hamer[0] and hamer[-1], "hamer_hands.json is missing in early episodes only"
    assert hamer == sorted(hamer)


def test_jq_pressure_rows(synth_episode):
    rows = _rows(synth_episode / keys.JQ_PRESSURE)
    assert list(rows[0]) == ["ts", "frame_index", "sensor_left", "sensor_right",
                             "quat_left", "quat_right"]
    ts = np.array([r["ts"] for r in rows])
    assert np.allclose(np.diff(ts), 1.0 / 30.0, atol=2e-6)
    assert abs(ts[0] - _start_s(synth_episode)) < 1.0
    assert [r["frame_index"] for r in rows] == list(range(len(rows)))
    assert synth.written_frames(synth_episode) == len(rows)
    raw = np.array([r["sensor_left"] + r["sensor_right"] for r in rows])
    assert raw.shape == (len(rows), 512) and raw.dtype.kind == "i"
    assert raw.min() >= 0 and 60 <= raw.max() <= 135
    quat = np.array([r["quat_left"] + r["quat_right"] for r in rows]).reshape(-1, 2, 4)
    assert np.allclose(np.linalg.norm(quat, axis=-1), 1.0, atol=1e-5)


def test_video_streams(synth_episode):
    n = len(_rows(synth_episode / keys.JQ_PRESSURE))
    cap = cv2.VideoCapture(str(synth_episode / keys.CHEST_VIDEO))
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(30.0)
    cap.release()
    chest = _video_frames(synth_episode / keys.CHEST_VIDEO)
    assert chest.shape == (n, keys.CAMERA_H, keys.CAMERA_W, 3)
    for name in (keys.LEFT_WRIST_VIDEO, keys.RIGHT_WRIST_VIDEO):
        assert _video_frames(synth_episode / name).shape == (n, 48, 64, 3)


def test_grids_follow_raw_through_the_maps(synth_corpus):
    per_hand_seen = False
    for ep in _episodes(synth_corpus):
        rows = _rows(ep / keys.JQ_PRESSURE)
        npz = np.load(ep / keys.PRESSURE_GRIDS)
        T = len(rows)
        assert int(npz[keys.KEY_NUM_FRAMES]) == T and int(npz[keys.KEY_GRID_SIZE]) == 21
        assert bool(npz[keys.KEY_SEPARATE_NORMALIZATION])
        per_hand = f"{keys.KEY_TACTILE_MAX}_left" in npz.files
        per_hand_seen |= per_hand
        peaks = []
        for hand in keys.HANDS:
            assert bool(npz[keys.KEY_BASELINE[hand]])
            raw = np.array([r[keys.KEY_SENSOR[hand]] for r in rows], np.float64)  # (T, 256)
            sfx = f"_{hand}" if per_hand else ""
            tmax = float(npz[keys.KEY_TACTILE_MAX + sfx])
            bmax = float(npz[keys.KEY_BEND_MAX + sfx])
            grid = npz[keys.KEY_GRID[hand]]
            assert grid.dtype == np.float32 and grid.shape == (T, 21, 21)
            expect = np.full((T, 21, 21), np.nan)
            for (r, c), ch in maps.cell_map(hand).items():
                div = bmax if ch in FLEXION_RAW[hand] else tmax
                expect[:, r, c] = np.clip((raw[:, ch] - raw[0, ch]) / div, 0.0, 1.0)
            np.testing.assert_allclose(grid, expect, atol=1e-6, equal_nan=True)
            off = np.isnan(grid)
            assert (off == off[0]).all() and off[0].sum() == 441 - keys.ONHAND_CELLS
            peaks.append(float(np.nanmax(grid)))
        # The maxima are the episode's own peaks: per hand, or shared by the two hands.
        assert (min(peaks) if per_hand else max(peaks)) == pytest.approx(1.0, abs=1e-6)
    assert per_hand_seen, "some episodes carry per-hand maxima (FORMAT.md's variant)"


# ------------------------------------------------------------------------------ joints
def _joint_rows(ep: Path) -> tuple[np.ndarray, np.ndarray, list]:
    rows = _rows(ep / keys.WILOR_HANDS)
    joints = np.full((len(rows), 2, 21, 3), np.nan)
    forms = []
    for t, row in enumerate(rows):
        assert set(row) == {"left_pos", "right_pos"}
        for i, hand in enumerate(keys.HANDS):
            v = row[keys.KEY_JOINTS[hand]]
            forms.append("null" if v is None else "nan" if np.isnan(np.array(v)).all()
                         else "zero" if not np.any(v) else "ok")
            if v is not None:
                joints[t, i] = np.asarray(v, np.float64)
    valid = np.isfinite(joints).all(axis=(2, 3)) & (np.abs(joints).sum(axis=(2, 3)) > 0)
    return joints, valid, forms


def test_joints_project_onto_the_dark_gloves(synth_corpus):
    cam = Pinhole.wilor_default()
    checked = 0
    step = 3  # every third frame keeps the test light
    for ep in _episodes(synth_corpus)[:3]:
        joints, valid, _ = _joint_rows(ep)
        joints, valid = joints[::step], valid[::step]
        frames = _video_frames(ep / keys.CHEST_VIDEO, step)  # (T / step, H, W, 3) uint8

        def gray(t, y, x):
            return frames[t, y, x].mean(axis=-1)

        assert (joints[valid][..., 2] > 1.0).all()  # in front of the camera
        # wrist, palm centre, then each fingertip (the narrowest part of the glove)
        for pts in [joints[:, :, 0], joints[:, :, [0, 5, 9, 13, 17]].mean(axis=2)] + [
                joints[:, :, j] for j in keys.FINGERTIP_JOINTS]:
            px = cam.project(pts)  # (T, 2, 2)
            t, h = np.nonzero(valid & (px[..., 0] > 2) & (px[..., 0] < 637)
                              & (px[..., 1] > 2) & (px[..., 1] < 477))
            x, y = np.rint(px[t, h, 0]).astype(int), np.rint(px[t, h, 1]).astype(int)
            assert len(t) > 0.8 * valid.sum()  # the hands are in view most of the time
            g = gray(t, y, x)
            assert np.median(g) < 50 and np.mean(g < 80) > 0.99, (np.median(g), np.mean(g < 80))
            checked += len(t)
        # A control: the same pixels shifted by 120 px are mostly not glove.
        px = cam.project(joints[:, :, 0])
        t, h = np.nonzero(valid & (px[..., 1] > 125) & (px[..., 1] < 477))
        y = np.rint(px[t, h, 1] - 120).astype(int)
        x = np.clip(np.rint(px[t, h, 0]).astype(int), 0, 639)
        assert np.median(gray(t, y, x)) > 80
    assert checked > 1000


def test_missing_detections(synth_corpus):
    valid_all, forms_all, longest = [], [], 0
    for ep in _episodes(synth_corpus):
        _, valid, forms = _joint_rows(ep)
        valid_all.append(valid)
        forms_all += forms
        for h in range(2):
            runs = np.diff(np.flatnonzero(np.diff(np.r_[0, ~valid[:, h], 0].astype(int))))[::2]
            longest = max(longest, int(runs.max()) if runs.size else 0)
    valid = np.concatenate(valid_all)
    missing = 1.0 - valid.mean(axis=0)
    assert np.all((missing > 0.08) & (missing < 0.15)), missing
    assert {"null", "nan"} <= set(forms_all)
    assert longest > keys.MAX_INTERP_GAP, "some gaps stay undrawn"


def test_missing_runs_exact_fraction_and_varied_lengths():
    rng = np.random.default_rng(5)
    lengths = set()
    for T in (150, 300, 400):
        codes = synth.missing_detections(rng, T, 0.11)
        assert (codes != synth.PRESENT).sum() == round(0.11 * T)
        edges = np.flatnonzero(np.diff(np.r_[0, codes != 0, 0].astype(int)))
        lengths |= set((edges[1::2] - edges[::2]).tolist())
    assert len(lengths) >= 4


# ---------------------------------------------------------------------------- sessions
def test_consecutive_sessions(synth_corpus):
    eps = _episodes(synth_corpus)
    by_task: dict[tuple[str, str], list[Path]] = {}
    for ep in eps:
        by_task.setdefault((ep.parent.parent.name, ep.parent.name), []).append(ep)
    near, far = 0, 0
    for group in by_task.values():
        starts = sorted(_start_s(p) for p in group)
        for a, b, p in zip(starts, starts[1:], sorted(group, key=lambda p: p.name)):
            duration = len(_rows(p / keys.JQ_PRESSURE)) / keys.FPS
            assert b - a > duration  # recorded one after the other, never overlapping
            near += b - a <= keys.SESSION_GAP_S
            far += b - a > keys.SESSION_GAP_S
    assert near >= 2 and far >= 1, "back-to-back sessions and the same task on another day"


def test_plan_is_chronological_and_deterministic():
    cfg = synth.SynthConfig(episodes=30, seed=4)
    plans = synth.plan_corpus(cfg)
    assert [p.index for p in plans] == list(range(30))
    assert all(a.start < b.start for a, b in zip(plans, plans[1:]))
    assert plans == synth.plan_corpus(cfg)
    assert len({p.scene for p in plans}) >= 3 and len({p.task for p in plans}) >= 6
    assert all(cfg.frames[0] <= p.num_frames <= cfg.frames[1] for p in plans)
    small = synth.plan_corpus(synth.SynthConfig(episodes=7, seed=4))
    strip = lambda p: (p.scene, p.task, p.start, p.num_frames, p.session)  # noqa: E731
    assert [strip(p) for p in small] == [strip(p) for p in plans[:7]]  # a prefix of the larger


# ------------------------------------------------------------------------ determinism
def test_deterministic_for_a_seed(tmp_path):
    cfg = synth.SynthConfig(episodes=2, frames=(60, 70), seed=3)
    a = synth.synthesize_corpus(tmp_path / "a", config=cfg)
    b = synth.synthesize_corpus(tmp_path / "b", config=cfg)
    # another seed, its pressure only: without video (the files but the videos do not depend
    # on it, d below) and one episode
    c = synth.synthesize_corpus(tmp_path / "c", config=synth.SynthConfig(
        episodes=1, frames=(60, 70), seed=4, video=False))
    assert [p.relative_to(tmp_path / "a") for p in a] == [p.relative_to(tmp_path / "b") for p in b]
    for pa, pb in zip(a, b):
        for f in sorted(pa.iterdir()):
            if f.suffix == ".mp4":
                assert np.array_equal(_video_frames(f), _video_frames(pb / f.name)), f.name
            else:
                assert f.read_bytes() == (pb / f.name).read_bytes(), f.name
    assert (a[0] / keys.JQ_PRESSURE).read_bytes() != (c[0] / keys.JQ_PRESSURE).read_bytes()
    # Without video every other file is the same: the scene texture has its own random stream.
    d = synth.synthesize_corpus(tmp_path / "d", config=synth.SynthConfig(
        episodes=2, frames=(60, 70), seed=3, video=False))
    for pa, pd in zip(a, d):
        assert not (pd / keys.CHEST_VIDEO).exists()
        for f in sorted(pd.iterdir()):
            assert f.read_bytes() == (pa / f.name).read_bytes(), f.name


def test_refuses_to_overwrite_foreign_folders(tmp_path):
    (tmp_path / "mine.txt").write_text("keep me")
    with pytest.raises(FileExistsError):
        synth.synthesize_corpus(tmp_path, config=synth.SynthConfig(episodes=1, frames=(49, 49)))
    with pytest.raises(FileExistsError, match="not a synthetic corpus"):
        synth.synthesize_corpus(tmp_path, config=synth.SynthConfig(episodes=1, frames=(49, 49)),
                                overwrite=True)
    assert (tmp_path / "mine.txt").read_text() == "keep me"


def test_cli(tmp_path, capsys):
    from dtwm_ros.cli import main

    out = tmp_path / "corpus"
    args = ["synth", "--out", str(out), "--episodes", "1", "--frames-per-episode", "60",
            "--workers", "1", "--no-video"]
    assert main(args) == 0
    assert "wrote 1 episodes (60 frames;" in capsys.readouterr().out
    (ep,) = _episodes(out)
    assert len(_rows(ep / keys.JQ_PRESSURE)) == 60 and not (ep / keys.CHEST_VIDEO).exists()
    assert main(args) == 1  # not empty
    assert main(args + ["--overwrite", "--seed", "1"]) == 0
    assert main(["synth", "--out", str(tmp_path / "x"), "--frames-per-episode", "10"]) == 2


def test_config_validation():
    with pytest.raises(ValueError, match="frames"):
        synth.SynthConfig(frames=(300, 200))
    with pytest.raises(ValueError, match="episodes"):
        synth.SynthConfig(episodes=0)
    with pytest.raises(ValueError, match="slip must end above press_min"):
        synth_events.ContactDynamics(press_start=(0.2, 0.5))
    with pytest.raises(ValueError, match="place must end below press_max"):
        synth_events.ContactDynamics(place_threshold=(1.6, 2.5))
    with pytest.raises(ValueError, match="fastest slip or place takes 8 frames"):
        synth_events.ContactDynamics(course_frames=(8, 40))
    with pytest.raises(ValueError, match="course_hazard"):
        synth_events.ContactDynamics(course_hazard=0.0)


# ----------------------------------------------------------------------- the world model
def _episode(seed: int = 0, frames: int = 400) -> synth.EpisodeContent:
    cfg = synth.SynthConfig(seed=seed, frames=(frames, frames))
    return synth.simulate_episode(synth.plan_corpus(cfg)[0], cfg)


def test_pose_does_not_depend_on_force():
    """Pressing and touching look the same: within a hold the fingers stay put while the force
    changes by far more than half."""
    content = _episode(1)
    checked = 0
    for hand in keys.HANDS:
        ev = content.events[hand]
        for cyc in ev.cycles:
            if cyc.release is None or cyc.release - cyc.contact < 40:
                continue
            sl = slice(cyc.contact + 8, cyc.release)
            press = ev.press[sl]
            if press.max() < 1.5 * press.min():
                continue
            assert ev.closure[sl].std(axis=0).max() < 0.02
            checked += 1
    assert checked >= 1


def test_flexion_follows_finger_closure():
    content = _episode(2)
    geo = synth_events.glove_geometry("left")
    raw = content.raw["left"].astype(np.float64)
    closure = content.events["left"].closure
    for ch, digit in zip(geo.flexion_raw, geo.flexion_digit):
        assert np.corrcoef(raw[:, ch], closure[:, digit])[0, 1] > 0.95
    assert set(geo.flexion_raw.tolist()) == FLEXION_RAW["left"]


def test_hand_withdraws_at_once_after_release():
    """A released hand moves from the first frame of the release (no pause), and within 1.2 s
    (36 frames) it gets far from where it let go (it may come back: a placed object is where
    its next grasp goes)."""
    cam = Pinhole.wilor_default()
    early, moved = [], []
    for seed in (3, 4):
        content = _episode(seed)
        for i, hand in enumerate(keys.HANDS):
            px = cam.project(content.joints[:, i, 0])  # (T, 2) wrist pixels
            for cyc in content.events[hand].cycles:
                if cyc.release is not None and cyc.release + 36 < len(px):
                    start = px[cyc.release - 1]
                    early.append(np.hypot(*(px[cyc.release + 3] - start)))
                    if np.hypot(*(px[cyc.end - 1] - start)) < 50.0:
                        continue  # it held an object that had fallen next to its rest spot
                    moved.append(np.hypot(*(px[cyc.release:cyc.release + 37] - start).T).max())
    assert len(moved) >= 4
    assert min(early) > 3.0, early  # moving within 4 frames
    assert min(moved) > 50.0, moved  # a tenth of the image or more


def test_slipped_object_falls_and_placed_object_stays():
    outcomes = set()
    for seed in range(4):
        content = _episode(seed)
        for hand in keys.HANDS:
            for cyc in content.events[hand].cycles:
                if cyc.release is None or cyc.release + 30 >= content.plan.num_frames:
                    continue
                held = [o for o in content.objects
                        if o.hand == hand and o.held[cyc.release - 1]]
                assert len(held) == 1
                pos = held[0].pos
                fall = pos[cyc.release + 30, 1] - pos[cyc.release - 1, 1]
                if cyc.outcome == synth_events.SLIP:  # down the image, toward the camera,
                    # unless it already lay on the table's front edge (it fell there before)
                    low = pos[cyc.release - 1, 1] > synth_world.FALL_LOWEST - 20.0
                    assert fall > 20.0 or low, fall
                else:
                    rest = slice(cyc.release, cyc.release + 30)
                    assert not held[0].held[rest].any()
                    assert np.allclose(pos[rest], pos[cyc.release - 1])
                outcomes.add(cyc.outcome)
    assert outcomes == {synth_events.SLIP, synth_events.PLACE}


# ------------------------------------------------------------------- the planted effect
def _contact_series(grid: np.ndarray, hand: str) -> tuple[np.ndarray, np.ndarray]:
    """Force and in-contact per frame by the paper's definition, from (T, 21, 21) grids."""
    first = {}
    for (r, c), ch in sorted(maps.cell_map(hand).items()):
        first.setdefault(ch, (r, c))
    cells = np.array([rc for ch, rc in sorted(first.items()) if ch not in FLEXION_RAW[hand]])
    v = np.nan_to_num(grid[:, cells[:, 0], cells[:, 1]])  # (T, P) pressure taxels
    return v.sum(axis=1), (v > 0.05).mean(axis=1) > 0.02


def _simulated_hands(n: int, T: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        ev = {h: synth_events.simulate_events(rng, T) for h in keys.HANDS}
        raw = {h: synth_events.tactile_raw(ev[h], h, rng) for h in keys.HANDS}
        mx = synth.episode_maxima(raw, per_hand=False)
        for h in keys.HANDS:
            yield ev[h], h, synth.grids_from_raw(raw[h], h, mx.tactile[h], mx.bend[h])


def test_release_is_fixed_by_the_force_course():
    """Every release is the frame after the force passed the grasp's hidden threshold, and the
    force course leads it by at least ``min_lead`` frames (what touch can foresee)."""
    dyn = synth_events.ContactDynamics()
    n_release = 0
    for ev, _, _ in _simulated_hands(40, 400, 11):
        for cyc in ev.cycles:
            if cyc.release is None:
                assert cyc.course_start is None
                continue
            n_release += 1
            ratio = ev.press[cyc.release - 2:cyc.release] / cyc.level  # (2,)
            if cyc.outcome == synth_events.SLIP:
                assert ratio[0] >= cyc.threshold > ratio[1]
            else:
                assert ratio[0] <= cyc.threshold < ratio[1]
            assert (ev.phase[cyc.release:cyc.release + 3] == synth_events.RELEASE).all()
            lead = cyc.release - cyc.course_start
            assert synth_events.MIN_LEAD <= dyn.course_frames[0] <= lead <= dyn.course_frames[1]
            course = ev.regime[cyc.course_start:cyc.release]
            assert (course == (synth_events.DECAY if cyc.outcome == synth_events.SLIP
                               else synth_events.RISE)).all()
            assert ev.regime[cyc.course_start - 1] == synth_events.STEADY or \
                ev.regime[cyc.course_start - 1] == synth_events.ONSET
    assert n_release > 100


def test_courses_begin_at_any_frame_not_on_the_clip_grid():
    """Issue #25: no decision grid tied to the clip cache's starts (0, 49, 98, ...): the
    frames at which force courses begin cover every phase of the 49-frame clip period about
    evenly, and the share in the observed frames 0..12 of a clip is near 13 / 49."""
    starts = np.array([c.course_start for ev, _, _ in _simulated_hands(60, 400, 5)
                       for c in ev.cycles if c.course_start is not None])
    assert starts.size > 300
    phase = starts % keys.CLIP_FRAMES
    assert np.unique(phase).size == keys.CLIP_FRAMES
    observed = (phase <= keys.OBSERVED_K).mean()
    assert abs(observed - 13 / 49) < 0.08, observed


def test_episode_events_are_written_and_read_back(tmp_path):
    content = _episode(0)
    events = synth_events.episode_events(content.events)
    n = sum(c.release is not None for ev in content.events.values() for c in ev.cycles)
    assert len(events) == n > 0
    assert [e["frame"] for e in events] == sorted(e["frame"] for e in events)
    for e in events:
        cyc = next(c for c in content.events[e["hand"]].cycles if c.release == e["frame"])
        assert e["kind"] == cyc.outcome and e["course_start"] == cyc.course_start
        assert content.events[e["hand"]].phase[e["frame"]] == synth_events.RELEASE
    synth_events.write_episode_events(tmp_path, content.events)
    assert synth_events.read_episode_events(tmp_path) == events
    doc = json.loads((tmp_path / synth_events.EVENTS_FILE).read_text())
    doc["version"] = 2
    (tmp_path / synth_events.EVENTS_FILE).write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="synth_events.json: not a synthetic events file"):
        synth_events.read_episode_events(tmp_path)


def test_planted_effect_release_follows_force_trend():
    """Measured as the paper does (terciles of the observed trend of hands in contact at frame
    12, release within chunk 1): a steady grip persists, a decaying or rising one lets go, the
    paper's U shape (2.5x / 1.8x in the corpus). At clip starts the courses that begin after
    frame 12 are not yet seen, so the ratio is far from the near-rule the force sets."""
    T, rows = 490, []
    for _, hand, grid in _simulated_hands(130, T, 123):
        force, contact = _contact_series(grid, hand)
        for c0 in range(0, T - 48, 49):
            f, ct = force[c0:c0 + 49], contact[c0:c0 + 49]
            if ct[12]:
                trend = (f[9:13].mean() - f[0:4].mean()) / f[12]
                rows.append((trend, not ct[13:29].all()))
    a = np.array(rows, np.float64)
    assert len(a) > 600
    group = np.digitize(a[:, 0], np.quantile(a[:, 0], [1 / 3, 2 / 3]))
    decaying, steady, rising = (a[group == g, 1].mean() for g in range(3))
    assert steady < 0.15 and decaying > 2.5 * steady and rising > 1.5 * steady, \
        (decaying, steady, rising)

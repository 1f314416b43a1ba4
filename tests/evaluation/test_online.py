"""Online self-evaluation (``dtwm_eval.online``): matching by stamp, bounded memory, scores that
agree with offline scoring by the evaluation library on the same frames."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from online_reference import offline_scores

from dtwm_data import keys
from dtwm_eval.online import OnlineEvaluator, PendingPrediction, SelfEvalConfig
from dtwm_eval.online_scores import (
    METRICS,
    Figure,
    RunningFigures,
    Scored,
    forecast_scores,
    forecast_scores_many,
    skill,
    worse_than_held,
)

K = 12
N = keys.PREDICT_FRAMES
MODEL_HW = (96, 128)


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    from dtwm_data.episode import read_episode
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    (path,) = synthesize_corpus(tmp_path_factory.mktemp("online") / "corpus",
                                config=SynthConfig(episodes=1, seed=5, frames=(K + 1 + N, K + 1 + N)))
    ep = read_episode(path)
    return ep.read_frames(0, ep.num_frames), ep.joints, ep.joints_valid, ep.ts


def small(frames, hw=MODEL_HW):
    return np.stack([cv2.resize(f, (hw[1], hw[0]), interpolation=cv2.INTER_AREA) for f in frames])


def pending(episode, forecast, k=K, n=N, extra=None):
    frames, joints, valid, ts = episode
    stamps = np.round(ts[k + 1:k + 1 + n] * 1e9).astype(np.int64)
    return PendingPrediction(t_k=float(ts[k]), stamps_ns=stamps, frames=forecast,
                             held=small(frames[k:k + 1])[0], start_joints=joints[k],
                             start_valid=valid[k], period=float(np.median(np.diff(ts))),
                             extra=extra or {})


def feed(ev, episode, lo, hi, joints=True):
    frames, j, valid, ts = episode
    for t in range(lo, hi):
        ev.add_frame(float(ts[t]), frames[t])
        if joints:
            for h, hand in enumerate(keys.HANDS):
                ev.add_joints(hand, float(ts[t]), j[t, h] if valid[t, h] else None)


def offline(forecast, episode, k=K):
    frames, joints, valid, _ = episode
    return offline_scores(forecast, frames[k + 1:k + 1 + N], joints[k:k + 1 + N],
                          valid[k:k + 1 + N])


def test_scores_agree_with_offline_scoring_and_skill_is_positive_when_the_model_is_better(episode):
    frames = episode[0]
    truth = small(frames[K + 1:K + 1 + N])  # a perfect forecast at the model resolution
    ev = OnlineEvaluator(SelfEvalConfig())
    feed(ev, episode, 0, K + 6)  # published after its first frames arrived
    ev.add_prediction(pending(episode, truth, extra={"spread/pixel": 1.5}))
    feed(ev, episode, K + 6, K + 1 + N)
    (scored,) = ev.poll()
    held = np.repeat(small(frames[K:K + 1]), N, axis=0)
    want_model, want_held = offline(truth, episode), offline(held, episode)
    for name in METRICS:
        np.testing.assert_allclose(scored.model[name], want_model[name], rtol=1e-12, equal_nan=True)
        np.testing.assert_allclose(scored.held[name], want_held[name], rtol=1e-12, equal_nan=True)
    assert np.isfinite([scored.model["psnr"], scored.model["left/hand_track_px"]]).all()
    # positive = model better, for higher-is-better scores and for pixel errors alike
    assert scored.skill["psnr"] > 0 and scored.skill["ssim"] > 0
    assert scored.skill["psnr"] == pytest.approx(scored.model["psnr"] - scored.held["psnr"])
    assert scored.extra == {"spread/pixel": 1.5}
    assert ev.counters()["scored"] == 1 and ev.counters()["pending"] == 0
    summary = ev.running.summary()
    assert summary["psnr"].n == 1 and summary["psnr"].beat == 1.0


def test_scoring_several_forecasts_at_once_gives_each_its_own_scores(episode):
    """The ground truth's side is computed once for all; each forecast still gets exactly the
    scores it gets alone, in its place."""
    from dtwm_data.skeleton import Pinhole, hand_centroids, render_skeletons
    from dtwm_data.video_io import resize_frames

    frames, joints, valid, _ = episode
    hw = (keys.CACHE_H, keys.CACHE_W)
    gt = resize_frames(frames[K + 1:K + 1 + N], hw, "bilinear")
    cen, ok = hand_centroids(render_skeletons(joints[K:K + 1 + N], valid[K:K + 1 + N],
                                              Pinhole.wilor_default(frames.shape[2], frames.shape[1]), hw))
    held = np.repeat(gt[:1], N, axis=0)
    forecasts = [gt, held, np.roll(gt, 3, axis=0)]
    gt_args = (gt, cen[1:], ok[1:], cen[0], ok[0])
    together = forecast_scores_many(forecasts, *gt_args)
    alone = [forecast_scores(f, *gt_args) for f in forecasts]
    for a, t in zip(alone, together):  # bit for bit (NaN where a hand is not measurable)
        assert list(t) == list(METRICS)
        np.testing.assert_array_equal([t[m] for m in METRICS], [a[m] for m in METRICS])
    assert together[0]["psnr"] == float("inf")  # the exact forecast in its place
    assert len({t["ssim"] for t in together}) == 3  # three forecasts, three different scores


def test_skill_sign_for_errors():
    s = skill({"psnr": 20.0, "left/hand_track_px": 4.0}, {"psnr": 21.0, "left/hand_track_px": 6.0})
    assert s == {"psnr": -1.0, "left/hand_track_px": 2.0}


def _tiny(episode, k, n=4):
    return pending(episode, np.zeros((n,) + MODEL_HW + (3,), np.uint8), k=k, n=n)


def test_pending_cap_drops_the_oldest_and_counts_it(episode):
    ev = OnlineEvaluator(SelfEvalConfig(max_pending=2))
    for k in (12, 13, 14):
        ev.add_prediction(_tiny(episode, k))
    assert [p.t_k for p in ev.pending] == [float(episode[3][13]), float(episode[3][14])]
    assert ev.dropped["pending_cap"] == 1 and "more than 2" in ev.last_drop


def test_take_ready_with_a_limit_leaves_the_rest_under_the_cap(episode):
    """A worker behind takes one complete prediction at a time; the others wait under
    ``max_pending``, so a new one sheds the oldest complete one instead of every complete one
    being held by the worker (up to 92 MiB of frames in session 24's soak)."""
    ev = OnlineEvaluator(SelfEvalConfig(max_pending=2, joints_grace_s=0.0))
    for k in (12, 13):
        ev.add_prediction(_tiny(episode, k))
    feed(ev, episode, 13, 20)
    (first,) = ev.take_ready(limit=1)
    assert first.t_k == float(episode[3][12]) and len(ev.pending) == 1 and ev.pending[0].complete
    ev.add_prediction(_tiny(episode, 14))
    ev.add_prediction(_tiny(episode, 15))  # the complete one waiting is the oldest: shed
    assert ev.dropped["pending_cap"] == 1
    assert [p.t_k for p in ev.pending] == [float(episode[3][14]), float(episode[3][15])]
    assert len(ev.take_ready()) == 2  # no limit: every complete one


def test_a_frame_that_never_arrives_drops_the_prediction_when_a_later_one_does(episode):
    ev = OnlineEvaluator(SelfEvalConfig())
    ev.add_prediction(_tiny(episode, K))
    feed(ev, episode, K + 1, K + 3, joints=False)
    feed(ev, episode, K + 4, K + 7, joints=False)  # frame K + 3 lost
    assert ev.poll() == []
    assert ev.dropped["missing_frames"] == 1 and ev.pending == []
    assert "1 of 4 predicted frames never arrived" in ev.last_drop
    assert f"t_K={episode[3][K]:.3f}" in ev.last_drop


def test_stamps_outside_the_tolerance_match_nothing(episode):
    frames, _, _, ts = episode
    ev = OnlineEvaluator(SelfEvalConfig(sync_tolerance=0.005))
    ev.add_prediction(_tiny(episode, K))
    for t in range(K + 1, K + 8):  # every frame 12 ms late: beyond 5 ms
        ev.add_frame(float(ts[t]) + 0.012, frames[t])
    assert ev.poll() == [] and ev.frames_matched == 0
    assert ev.dropped["missing_frames"] == 1


def test_a_prediction_whose_frames_stop_coming_expires(episode):
    now = [0.0]
    ev = OnlineEvaluator(SelfEvalConfig(max_age_s=2.0), clock=lambda: now[0])
    ev.add_prediction(_tiny(episode, K))
    feed(ev, episode, K + 1, K + 3, joints=False)  # then the camera stops
    now[0] = 1.0
    assert ev.poll() == [] and len(ev.pending) == 1
    now[0] = 2.5
    assert ev.poll() == [] and ev.pending == [] and ev.dropped["expired"] == 1


def test_the_frame_history_is_bounded(episode):
    frames, _, _, ts = episode
    ev = OnlineEvaluator(SelfEvalConfig(history_frames=5))
    for t in range(20):
        ev.add_frame(float(ts[t]), frames[t])
        ev.add_joints("left", float(ts[t]), None)
    assert len(ev._frames) == 5 and len(ev._joints["left"]) == 10
    assert ev._frames[0][1].shape == (keys.CACHE_H, keys.CACHE_W, 3)  # kept reduced


def test_frames_are_matched_as_they_arrive_not_only_when_the_worker_looks(episode):
    """A worker busy for longer than the history lasts still finds every frame its waiting
    prediction predicted: matched from the history when it looked, the first had left it, and
    the prediction was dropped as ``missing_frames`` with every frame delivered."""
    ev = OnlineEvaluator(SelfEvalConfig(history_frames=2, joints_grace_s=0.0))
    feed(ev, episode, 0, K + 2)  # published after its first predicted frame arrived
    ev.add_prediction(_tiny(episode, K))  # predicts K+1 .. K+4
    feed(ev, episode, K + 2, K + 8)  # the worker does not look meanwhile
    (p,) = ev.take_ready()
    assert p.complete and ev.dropped["missing_frames"] == 0
    assert p.joints_valid.any()  # the joints too


def test_history_before_the_newest_t_k_is_let_go_and_every_prediction_still_scores(episode):
    ts = episode[3]
    ev = OnlineEvaluator(SelfEvalConfig())
    feed(ev, episode, 0, K + 3)  # a prediction is published after its first frames arrived
    ev.add_prediction(_tiny(episode, K))  # predicts K+1 .. K+4
    ev.add_prediction(_tiny(episode, K + 2))  # predicts K+3 .. K+6
    assert ev.poll() == []
    assert [s for s, _ in ev._frames] == []  # every kept frame was at or before t_K = ts[K + 2]
    assert [g is not None for g in ev.pending[0].gt] == [True, True, False, False]  # taken first
    feed(ev, episode, K + 3, K + 7)
    assert [s.t_k for s in ev.poll()] == [float(ts[K]), float(ts[K + 2])]
    assert min(s for s, _ in ev._frames) > round(ts[K + 2] * 1e9)


def test_the_frames_held_are_counted_once_each(episode):
    ev = OnlineEvaluator(SelfEvalConfig())
    feed(ev, episode, 0, K + 3)
    frame = keys.CACHE_H * keys.CACHE_W * 3
    assert ev.frames_held_bytes() == (K + 3) * frame
    p = _tiny(episode, K)
    ev.add_prediction(p)
    own = p.frames.nbytes + p.held.nbytes
    assert ev.frames_held_bytes() == (K + 3) * frame + own
    assert ev.poll() == [] and len(ev._frames) == 2  # let go up to t_K: two matched, kept by it
    assert ev.frames_held_bytes() == 2 * frame + own  # in the history and the prediction: once
    counters = ev.counters()
    assert counters["history_frames"] == 2
    assert counters["frames_held_mib"] == round((2 * frame + own) / 2**20)


def test_joints_late_wait_for_the_grace_period(episode):
    now = [0.0]
    ev = OnlineEvaluator(SelfEvalConfig(joints_grace_s=0.5), clock=lambda: now[0])
    ev.add_prediction(_tiny(episode, K))
    feed(ev, episode, K + 1, K + 5, joints=False)
    assert ev.take_ready() == []  # every frame in, no joints yet
    now[0] = 0.6
    (p,) = ev.take_ready()
    assert not p.joints_valid.any()


def _scored(t_k, psnr_skill):
    return Scored(t_k=t_k, model={"psnr": 20.0 + psnr_skill}, held={"psnr": 20.0},
                  skill={"psnr": psnr_skill})


def test_running_figures_cover_the_window_in_stamp_time():
    run = RunningFigures(window_s=30.0)
    for t, s in ((0.0, 1.0), (10.0, -1.0), (35.0, -2.0), (36.0, 0.0)):
        run.add(_scored(t, s))
    fig = run.summary()["psnr"]
    assert len(run) == 3  # t_K 0 fell out of [6, 36]
    assert fig.n == 3 and fig.skill == pytest.approx(-1.0)
    assert fig.beat == 0.0  # a tie is no win
    assert fig.model == pytest.approx(19.0) and fig.held == 20.0
    assert run.summary()["left/hand_iou"].n == 0


def test_worse_than_held_needs_enough_predictions():
    fig = {"psnr": Figure(model=19.0, held=20.0, skill=-1.0, beat=0.0, n=2)}
    assert worse_than_held(fig, min_n=3) == []
    fig["psnr"].n = 3
    assert worse_than_held(fig, min_n=3) == ["psnr"]


def test_config_is_validated():
    with pytest.raises(ValueError, match="max_pending"):
        SelfEvalConfig(max_pending=0)
    with pytest.raises(ValueError, match="window_s"):
        SelfEvalConfig(window_s=0.0)
    with pytest.raises(ValueError, match=r"^SelfEvalConfig\.score_hw: must be \(H, W\) >= 8"):
        SelfEvalConfig(score_hw=(4, 640))
    cfg = SelfEvalConfig(window_s=12.0, score_hw=(96, 128))
    assert SelfEvalConfig.from_json(cfg.to_json()) == cfg  # nested metric configs included


def test_stamps_jumping_back_restart_the_evaluation(episode):
    ev = OnlineEvaluator(SelfEvalConfig())
    ev.running.add(_scored(50.0, 1.0))
    feed(ev, episode, 20, 49, joints=False)
    ev.poll()
    ev.add_prediction(_tiny(episode, K))  # t_K before the newest frame: a looping bag
    feed(ev, episode, 0, 5, joints=False)
    ev.poll()
    assert ev.dropped["time_jump"] == 1 and len(ev.running) == 0
    assert "jumped back" in ev.last_drop


def test_a_prediction_from_before_a_jump_back_is_dropped_and_the_next_ones_still_score(episode):
    """A bag on --loop: the prediction at the end of a pass is published after the camera
    restarted. Kept, its t_K let go of every new frame as already matched, and the next
    predictions, published after their first frames, missed those (``missing_frames``)."""
    _, _, _, ts = episode
    ev = OnlineEvaluator(SelfEvalConfig(joints_grace_s=0.0))
    feed(ev, episode, 20, 49, joints=False)
    feed(ev, episode, 0, 3, joints=False)  # stamps jump back: a new pass
    ev.add_prediction(_tiny(episode, 40))  # predicted on the old pass, published now
    assert ev.dropped["time_jump"] == 1 and ev.pending == []
    assert f"t_K={ts[40]:.3f} is from before" in ev.last_drop
    ev.take_ready()  # the worker looks
    feed(ev, episode, 3, 5, joints=False)
    ev.take_ready()
    ev.add_prediction(_tiny(episode, 2))  # frames 3 and 4 are in; 5 and 6 to come
    feed(ev, episode, 5, 10, joints=False)
    (ready,) = ev.take_ready()
    assert ready.t_k == float(ts[2]) and ev.dropped["missing_frames"] == 0


def test_the_cpu_share_skips_predictions_on_arrival_before_they_hold_a_frame(episode):
    """Scoring costs 0.3 CPU-s a prediction and may take 15 % of a core: one prediction is
    taken every 2 s, the ones between are dropped as ``budget`` when they arrive."""
    now = [100.0]
    ev = OnlineEvaluator(SelfEvalConfig(cpu_share=0.15), clock=lambda: now[0])
    ev.add_prediction(_tiny(episode, 12))  # no cost measured yet: taken
    ev.note_cost(0.3)
    assert ev.cost_s == pytest.approx(0.3) and ev.counters()["score_cpu_ms"] == 300
    taken = []
    for i, k in enumerate(range(13, 19)):  # one a second
        now[0] = 101.0 + i
        n = len(ev.pending)
        ev.add_prediction(_tiny(episode, k))
        taken.append(len(ev.pending) > n)
    assert ev.dropped["budget"] == 3 and "15% of a core" in ev.last_drop
    assert ev.frames_held_bytes() == sum(p.frames.nbytes + p.held.nbytes for p in ev.pending)
    # the first was taken before any cost was known; from then on 0.3 / 0.15 = 2 s apart
    assert taken == [True, False, True, False, True, False]
    ev.note_cost(0.8)  # the running cost follows the measurements
    assert ev.cost_s == pytest.approx(0.8 * 0.2 + 0.3 * 0.8)
    free = OnlineEvaluator(SelfEvalConfig(cpu_share=1.0, max_pending=64), clock=lambda: now[0])
    free.note_cost(0.0)  # scoring as fast as it comes: nothing skipped
    for k in range(12, 18):
        free.add_prediction(_tiny(episode, k))
    assert free.dropped["budget"] == 0
    with pytest.raises(ValueError, match="cpu_share"):
        SelfEvalConfig(cpu_share=0.0)


def test_a_prediction_skipped_for_the_budget_still_lets_the_history_go(episode):
    """Skipped on arrival, its t_K still says no later prediction needs the frames before it:
    kept, the history stayed full (47 MiB at 320 x 432) while one prediction in ten was taken."""
    _, _, _, ts = episode
    now = [100.0]
    ev = OnlineEvaluator(SelfEvalConfig(cpu_share=0.15), clock=lambda: now[0])
    ev.note_cost(0.3)
    ev.add_prediction(_tiny(episode, 5))  # taken (t=100); the next before t=102 is skipped
    feed(ev, episode, 0, 30, joints=False)
    ev.take_ready()
    ev.add_prediction(_tiny(episode, 25))
    assert ev.dropped["budget"] == 1
    ev.take_ready()
    assert [t for t, _ in ev._frames] == [round(float(t) * 1e9) for t in ts[26:30]]


def test_a_prediction_under_way_lets_the_history_go_up_to_its_t_k_and_still_scores(episode):
    """``started(t_K)`` when the model thread takes a window: the frames at or before t_K go at
    once, and those arriving while it runs stay, so it is still matched whole when published;
    a prediction already waiting keeps matching on arrival. A t_K from before the stamps jumped
    back lets nothing go."""
    ts = episode[3]
    ev = OnlineEvaluator(SelfEvalConfig(joints_grace_s=0.0))
    feed(ev, episode, 0, K + 1)
    ev.add_prediction(_tiny(episode, 4))  # waiting, predicts 5 .. 8: matched from the history
    ev.started(float(ts[K]))
    assert [s for s, _ in ev._frames] == []  # every frame was at or before t_K
    feed(ev, episode, K + 1, K + 3)  # arrive while the prediction runs
    assert [s for s, _ in ev._frames] == [round(ts[K + 1] * 1e9), round(ts[K + 2] * 1e9)]
    ev.add_prediction(_tiny(episode, K))  # published: predicts K+1 .. K+4
    feed(ev, episode, K + 3, K + 5)
    assert sorted(s.t_k for s in ev.poll()) == [float(ts[4]), float(ts[K])]
    ev.started(float(ts[K]) + 10.0)  # a window's t_K far ahead of every frame: stale, ignored
    assert [s for s, _ in ev._frames] == [round(ts[t] * 1e9) for t in range(K + 1, K + 5)]

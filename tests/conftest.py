"""Shared fixtures. Tests mirror the source tree (tests/data, tests/model, ...)."""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path

import pytest

# One DDS domain per test process, so parallel CI jobs and a developer's own ROS graph never
# see each other's topics. Set before anything imports rclpy. pytest-xdist's workers inherit
# the controller's environment, domain included, so each worker moves to its own domain.
_WORKER = os.environ.get("PYTEST_XDIST_WORKER")
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 200))
if _WORKER:
    os.environ["ROS_DOMAIN_ID"] = str(1 + (int(os.environ["ROS_DOMAIN_ID"]) + 1 + int(_WORKER[2:])) % 200)
    # two workers on two cores: a second OpenMP thread each would only spin against the other
    os.environ["OMP_NUM_THREADS"] = "1"
os.environ.setdefault("OMP_NUM_THREADS", "2")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: launches processes (accelerate) and takes over ~20 s "
                                       "of CPU; the suite runs it, -m 'not slow' leaves it out")


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return int(os.environ["ROS_DOMAIN_ID"])


# ------------------------------------------------------------------ synthetic corpus
SYNTH_CORPUS_EPISODES = 6
SYNTH_CORPUS_FRAMES = (150, 400)


def _synth_episode_dirs(root):
    """Episode folders of a synthetic corpus root, chronological (their names are start times)."""
    from dtwm_data import keys

    eps = [p for p in root.glob("*/*/*")
           if p.is_dir() and p.parent.name not in keys.NON_TASK_DIRS]
    return sorted(eps, key=lambda p: p.name)


@pytest.fixture(scope="session")
def synth_corpus(tmp_path_factory):
    """Root (Path) of a 6-episode synthetic EgoTouch corpus, seed 0, written once per session.

    Three back-to-back Home episodes, one in another scene, and the first task again on a later
    day (``dtwm_data.synth.plan_corpus``); 150-400 frames each. Treat it as read-only: copy an
    episode before corrupting it.
    """
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    def build(folder):
        synthesize_corpus(folder / "egotouch", config=SynthConfig(
            episodes=SYNTH_CORPUS_EPISODES, seed=0, frames=SYNTH_CORPUS_FRAMES))

    return built_once(tmp_path_factory, "synth_corpus", build) / "egotouch"


def built_once(tmp_path_factory, name: str, build) -> Path:
    """``build(folder)`` once per test session, the folder shared by the pytest-xdist workers.

    Why: each worker has its own session fixtures, so a corpus both workers' files use would be
    rendered twice (~13 s of CPU each time on two busy cores). The workers' temporary folders
    share the session's folder (``<basetemp>/popen-gwN``); the first worker to get there builds
    under an exclusive lock, the other waits and reuses it. A build that fails leaves no
    ``.complete`` mark, so the next one starts over. Without workers: a fresh folder, as before.
    """
    if not _WORKER:
        folder = tmp_path_factory.mktemp(name)
        build(folder)
        return folder
    shared = tmp_path_factory.getbasetemp().parent
    folder = shared / name
    with open(shared / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not (folder / ".complete").exists():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            build(folder)
            (folder / ".complete").touch()
    return folder


@pytest.fixture(scope="session")
def synth_episode(synth_corpus):
    """The first (earliest) episode folder of ``synth_corpus`` (Home scene)."""
    return _synth_episode_dirs(synth_corpus)[0]


@pytest.fixture(scope="session")
def synth_episode_clips(synth_corpus, synth_episode, tmp_path_factory):
    """Clip cache (Path, ``dtwm_data.clips`` layout) of ``synth_episode`` alone, default clip
    config, built once per session (the codec and corpus-statistics tests read it). Read-only."""
    from dtwm_data.clips import build_clip_cache

    return built_once(tmp_path_factory, "synth_episode_clips", lambda folder: build_clip_cache(
        synth_corpus, folder / "cache", episodes=[synth_episode], progress=False)) / "cache"


# ------------------------------------------------------------------------------ markers
# `ros`: the test starts a DDS participant (rclpy). `slow`: it builds, trains or samples a
# model, runs a benchmark or an experiment, or needs the session's synthetic corpus (video rendering).
# `make test-fast` runs the rest (-m "not ros and not slow"); `make test` runs everything.
SLOW_FOLDERS = ("model", "benchmarks", "experiments", "reliability")
SLOW_MODULES = ("evaluation/test_eval.py", "evaluation/test_commands.py",
                "evaluation/test_lpips_metric.py", "evaluation/test_scoring.py",
                "dtwm_ros/test_package.py", "dtwm_ros/test_prediction_loop.py",
                "bags/test_convert.py", "data/test_synth.py", "data/test_clips.py", "test_layers.py")
# single tests over about a second on two free cores (pytest --durations)
SLOW_TESTS = ("data/test_window.py::test_memory_is_bounded_over_20k_messages",
              "data/test_contact_stats.py::test_planted_effect_in_the_synthetic_world",
              "evaluation/test_tables.py::test_report_writes_every_table_and_figure",
              "evaluation/test_stats.py::test_bootstrap_agrees_with_the_normal_approximation_on_many_clips",
              "bags/test_replay.py::test_schedule_of_a_real_bag")
SLOW_FIXTURES = {"synth_corpus", "synth_episode"}
ROS_FOLDERS = ("reliability",)


def _rel(item) -> str:
    return item.path.relative_to(item.config.rootpath / "tests").as_posix()


def _marks(item) -> set[str]:
    rel = _rel(item)
    folder = rel.split("/")[0]
    out = set()
    uses = set(getattr(item, "fixturenames", ()))
    if folder in ROS_FOLDERS or "ros_domain_id" in uses \
            or getattr(item.module, "rclpy", None) is not None:
        out.add("ros")
    test = f"{rel}::{item.originalname}"
    if folder in SLOW_FOLDERS or rel in SLOW_MODULES or test in SLOW_TESTS or uses & SLOW_FIXTURES:
        out.add("slow")
    return out


# The files that take longest (pytest --durations on two cores: node processes, replays, a
# short soak) go first, longest first. With --no-loadscope-reorder (the Makefile) pytest-xdist's
# loadfile hands out files in collection order, so a long file left to the end would run alone on
# one core while the other idles.
LONG_FIRST = ("dtwm_ros/test_self_evaluation_node.py", "reliability/test_shutdown.py",
              "reliability/test_soak_smoke.py", "reliability/test_node_faults.py",
              "dtwm_ros/test_predictor_node.py", "dtwm_ros/test_field_camera.py",
              "evaluation/test_eval_sharded.py", "model/training/test_distributed.py",
              "dtwm_ros/test_replay_node.py", "reliability/test_atomic_writes.py",
              "benchmarks/test_online_latency.py", "reliability/test_guard.py",
              "evaluation/test_eval.py", "model/commands/test_train_motion_command.py")


def pytest_collection_modifyitems(config, items):
    for item in items:
        for name in _marks(item):
            item.add_marker(getattr(pytest.mark, name))
    rank = {rel: i for i, rel in enumerate(LONG_FIRST)}
    items.sort(key=lambda item: rank.get(_rel(item), len(rank)))  # stable: the rest keep their order

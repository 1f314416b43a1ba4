"""Shared fixtures. Tests mirror the source tree (tests/data, tests/model, ...)."""

from __future__ import annotations

import os

import pytest

# One DDS domain per test process, so parallel CI jobs and a developer's own ROS graph never
# see each other's topics. Set before anything imports rclpy.
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 200))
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

    root = tmp_path_factory.mktemp("synth_corpus") / "egotouch"
    synthesize_corpus(root, config=SynthConfig(episodes=SYNTH_CORPUS_EPISODES, seed=0,
                                               frames=SYNTH_CORPUS_FRAMES))
    return root


@pytest.fixture(scope="session")
def synth_episode(synth_corpus):
    """The first (earliest) episode folder of ``synth_corpus`` (Home scene)."""
    return _synth_episode_dirs(synth_corpus)[0]

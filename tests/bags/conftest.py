"""Fixtures of the bag tests: one short synthetic episode and its bags (both storages).

The episode comes from the project's synthetic-corpus generator (``dtwm_data.synth``, the real
EgoTouch layout: 640x480 chest.mp4, pressure_grids.npz, jq_pressure.json, wilor_hands.json with
undetected hands), at the shortest length it writes (one 49-frame clip), so the round trips
compare every frame while staying quick. The shared ``synth_episode`` (150-400 frames) would
cost seconds per conversion and ~0.7 GB to hold frames and read-back side by side.
"""

from __future__ import annotations

from pathlib import Path

import pytest

SHORT_FRAMES = 49  # the synthesizer's minimum (one clip)


def short_synth_episode(root: Path, seed: int = 7) -> Path:
    """Write a one-episode synthetic corpus under ``root``; return the episode folder."""
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    cfg = SynthConfig(episodes=1, seed=seed, frames=(SHORT_FRAMES, SHORT_FRAMES))
    (episode,) = synthesize_corpus(root / "egotouch", config=cfg)
    return Path(episode)


@pytest.fixture(scope="session")
def bag_episode(tmp_path_factory) -> Path:
    return short_synth_episode(tmp_path_factory.mktemp("bag_episode"))


@pytest.fixture(scope="session")
def episode_bags(bag_episode, tmp_path_factory) -> dict:
    """``{storage: (bag path, ConversionSummary)}`` for mcap and sqlite3."""
    from dtwm_bags.convert import convert_episode

    out = tmp_path_factory.mktemp("bags")
    return {s: (out / s, convert_episode(bag_episode, out / s, storage=s))
            for s in ("mcap", "sqlite3")}

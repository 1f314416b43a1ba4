"""Fixtures of the evaluation tests: small synthetic clips and a random-trunk LPIPS.

The LPIPS metric here is built with a randomly initialised AlexNet trunk (the ImageNet weights
are not available offline); its scores are named ``lpips_random_backbone`` and only check the
pipeline, never the metric's values.
"""

from __future__ import annotations

import pytest
from eval_factory import SPLIT, make_rows

from dtwm_eval.config import HandMetricConfig, ScoreConfig
from dtwm_eval.lpips_metric import LPIPSMetric
from dtwm_eval.synthetic import synthetic_pair

SMALL_HW = (64, 96)


@pytest.fixture(scope="session")
def clip_cache(tmp_path_factory):
    """(root, clip ids): a 3-clip cache of one synthetic episode with a ``heldout_episodes``
    split, and ``root/score.json``, a small ScoreConfig."""
    import json

    from dtwm_data import keys
    from dtwm_data.clips import ClipStore, build_clip_cache
    from dtwm_data.synth import SynthConfig, synthesize_corpus

    root = tmp_path_factory.mktemp("eval")
    synthesize_corpus(root / "corpus", config=SynthConfig(episodes=1, frames=(150, 150)))
    build_clip_cache(root / "corpus", root / "cache", progress=False)
    ids = ClipStore(root / "cache").clip_ids
    assert len(ids) == 3
    (root / "cache" / keys.SPLITS_DIR).mkdir()
    (root / "cache" / keys.SPLITS_DIR / f"{SPLIT}.txt").write_text("\n".join(ids) + "\n")
    (root / "score.json").write_text(json.dumps({"score_hw": [160, 216], "hand": {"crop_size": 48}}))
    return root, ids


@pytest.fixture(scope="session")
def tiny_eval_checkpoint(clip_cache, tmp_path_factory):
    """A random tiny checkpoint whose PCA codec is fitted on the clip cache."""
    import dataclasses

    import numpy as np

    from dtwm_data import keys
    from dtwm_data.channels import ChannelStats, layout
    from dtwm_data.clips import ClipStore
    from dtwm_model import checkpoint as ckpt
    from dtwm_model.network.codec import build_codec
    from dtwm_model.network.inputs import frames_to_tensor
    from dtwm_model.network.loading import apply_lora, build_model
    from dtwm_model.network.pipeline_config import DTWMConfig
    from dtwm_model.network.text import PromptEncoder

    root, ids = clip_cache
    cfg = DTWMConfig.tiny()
    # a random transformer with no motion layer: the frame-K anchor (the motion anchor needs a layer)
    cfg.model = dataclasses.replace(cfg.model, anchor="held")
    model = apply_lora(build_model(cfg.model))
    codec = build_codec(cfg.codec)
    store = ClipStore(root / "cache")
    codec.fit(frames_to_tensor(store[c].video, (cfg.height, cfg.width)) for c in ids)
    stats = ChannelStats(mean={h: np.full(layout(h).num_channels, 0.4) for h in keys.HANDS},
                         std={h: np.full(layout(h).num_channels, 0.3) for h in keys.HANDS})
    text = PromptEncoder(cfg.text, use_disk_cache=False)
    path = tmp_path_factory.mktemp("tiny_ckpt") / "tiny"
    ckpt.save_checkpoint(path, model, cfg, stats=stats, codec=codec, text=text)
    return path


@pytest.fixture(scope="session")
def random_lpips() -> LPIPSMetric:
    return LPIPSMetric(random_backbone=True, seed=0)


@pytest.fixture(scope="session")
def small_pair():
    return synthetic_pair(seed=3, hw=SMALL_HW)


@pytest.fixture()
def small_config() -> ScoreConfig:
    return ScoreConfig(score_hw=SMALL_HW, hand=HandMetricConfig(crop_size=24), hand_crop_size=64)


@pytest.fixture()
def score_rows() -> list[dict]:
    return make_rows()

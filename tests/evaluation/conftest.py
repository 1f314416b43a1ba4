"""Fixtures of the evaluation tests: small synthetic clips and a random-trunk LPIPS.

The LPIPS metric here is built with a randomly initialised AlexNet trunk (the ImageNet weights
are not available offline); its scores are named ``lpips_random_backbone`` and only check the
pipeline, never the metric's values.
"""

from __future__ import annotations

import pytest

from dtwm_eval.config import HandMetricConfig, ScoreConfig
from dtwm_eval.lpips_metric import LPIPSMetric
from dtwm_eval.synthetic import synthetic_pair
from eval_factory import make_rows

SMALL_HW = (64, 96)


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

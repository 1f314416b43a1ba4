"""Cumulative windows and the block formula of the horizon analysis."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_eval import horizon


def test_block_means_equal_direct_means():
    per_frame = np.random.default_rng(0).random(36)
    cum = horizon.cumulative_means(per_frame, horizon.HORIZONS)
    blocks = horizon.block_means(cum)
    assert [(a, b) for a, b, _ in blocks] == [(0, 8), (8, 16), (16, 24), (24, 36)]
    for a, b, v in blocks:
        assert v == pytest.approx(per_frame[a:b].mean())


def test_paper_table_blocks_from_its_cumulative_values():
    """Table 'Scoring window', control on held-out episodes."""
    blocks = horizon.block_means({8: 0.2727, 16: 0.3593, 24: 0.4265, 36: 0.4905})
    # the paper prints 0.2727, 0.4459, 0.5610, 0.6185 (from unrounded cumulative means)
    assert [v for _, _, v in blocks] == pytest.approx([0.2727, 0.4459, 0.5610, 0.6185], abs=2e-4)


def test_labels():
    assert horizon.frames_label(0, 8) == "frames 13 to 20"
    assert horizon.frames_label(24, 36) == "frames 37 to 48"
    assert horizon.chunk_label(8, 16) == "(first chunk)"
    assert horizon.chunk_label(16, 24) == "(second chunk)"
    assert horizon.chunk_label(24, 36) == "(second and third chunks)"
    assert horizon.window_column("lpips", 8, 36) == "lpips_w8"
    assert horizon.window_column("lpips", 36, 36) == "lpips"
    with pytest.raises(ValueError):
        horizon.cumulative_means(np.zeros(5), (8,))

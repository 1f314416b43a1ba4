"""The shared names: per-hand names come from one pattern, in ``HANDS`` order, and spell the
corpus keys as FORMAT.md does."""

from __future__ import annotations

from dtwm_data import keys


def test_per_hand_fills_the_pattern_for_each_hand_in_order():
    assert keys.per_hand("sensor_{}") == {"left": "sensor_left", "right": "sensor_right"}
    assert tuple(keys.per_hand("{}")) == keys.HANDS


def test_per_hand_corpus_keys_are_the_format_spellings():
    assert keys.KEY_JOINTS == {"left": "left_pos", "right": "right_pos"}
    assert keys.KEY_GRID == {"left": "left_pressure_grid", "right": "right_pressure_grid"}
    assert keys.KEY_BASELINE == {"left": "baseline_corrected_left", "right": "baseline_corrected_right"}

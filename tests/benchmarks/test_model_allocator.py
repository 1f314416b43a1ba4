"""``benchmarks/model_allocator.py``'s summary: the gain is paired by round, against ``fixed``."""

from __future__ import annotations

import pytest

from benchmarks.model_allocator import summarise


def _round(ms, faults=100, rss=800.0):
    return {"ms": ms, "faults": [faults] * len(ms), "rss_mib": rss, "huge_mib": 0.0}


def test_the_gain_is_the_median_of_the_per_round_ratios_against_fixed():
    # round 2 is a slow phase for both: pairing by round keeps the gain at 2x
    runs = {"fixed": [_round([200, 210, 190]), _round([600, 600, 600]), _round([300, 300])],
            "fixed+hugepages": [_round(ms, faults=10, rss=804.0)
                                for ms in ([100, 105, 95], [300, 300, 300], [150, 150])]}
    rows = {r["setting"]: r for r in summarise(runs)}
    assert rows["fixed"]["gain_vs_fixed"] == pytest.approx(1.0)
    fast = rows["fixed+hugepages"]
    assert fast["gain_vs_fixed"] == pytest.approx(2.0)
    assert fast["gain_ci"] == pytest.approx([2.0, 2.0])
    assert fast["ms"] == pytest.approx(150.0)
    assert (fast["faults_per_prediction"], fast["rss_mib"]) == (10.0, 804.0)

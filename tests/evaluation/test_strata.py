"""Touch-relevant strata from a clip's own glove readings."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_eval import strata as st

F = 49


def _hands(left_contact, left_force, right_contact=None, right_force=None):
    rc = [False] * F if right_contact is None else right_contact
    rf = [0.0] * F if right_force is None else right_force
    return (np.stack([np.asarray(left_contact, bool), np.asarray(rc, bool)], axis=1),
            np.stack([np.asarray(left_force, float), np.asarray(rf, float)], axis=1))


def _stratum(contact, force):
    return st.stratum_of(st.clip_events(*_hands(contact, force)))


def test_release_in_chunk_1_or_2_is_touch_relevant():
    assert _stratum([t < 20 for t in range(F)], [5.0] * F) == "touch_relevant"  # chunk 1
    ev = st.clip_events(*_hands([t < 35 for t in range(F)], [5.0] * F))
    assert ev["release_chunk2"] and not ev["release_chunk1"]
    assert _stratum([t < 46 for t in range(F)], [5.0] * F) == "other"  # only in frames 45-48


def test_a_slip_is_a_force_drop_below_half_with_contact_kept():
    held = [True] * F
    assert _stratum(held, [5.0 if t < 25 else 2.0 for t in range(F)]) == "touch_relevant"
    assert _stratum(held, [5.0 if t < 25 else 3.0 for t in range(F)]) == "nothing_happens"  # -40%


def test_nothing_happens_and_onsets():
    assert _stratum([False] * F, [0.0] * F) == "nothing_happens"
    assert _stratum([True] * F, [5.0] * F) == "nothing_happens"
    assert _stratum([t > 20 for t in range(F)], [1.0] * F) == "other"  # a grasp onset
    # a release inside the observation (frame 5) is not an event of the predicted window
    assert _stratum([t != 5 for t in range(F)], [5.0] * F) == "nothing_happens"


def test_pressure_grids_and_the_strata_file(tmp_path):
    p = np.zeros((F, 2, 21, 21), np.float32)
    p[:20, 0, 5:12, 5:12] = 0.5  # left hand presses until frame 19, then lets go
    row = st.pressure_strata(p)
    assert row["stratum"] == "touch_relevant" and row["release_chunk1"]
    path = st.write_strata(tmp_path / "strata.csv", {"a/000": row, "b/001": st.pressure_strata(p * 0)})
    assert st.read_strata(path) == {"a/000": "touch_relevant", "b/001": "nothing_happens"}
    lists = st.write_split_lists(tmp_path / "lists", st.read_strata(path))
    assert lists["touch_relevant"].read_text() == "a/000\n"
    path.write_text("clip_id,stratum\nx,bogus\n")
    with pytest.raises(ValueError, match="line 2: unknown stratum 'bogus'"):
        st.read_strata(path)

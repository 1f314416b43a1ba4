"""DiagnosticArray builders: the contract's statuses, keys, levels and values."""

from __future__ import annotations

import numpy as np
import pytest

from dtwm_data import keys
from dtwm_msg_adapters import diagnostics as dg
from dtwm_msg_adapters.types import MessageError, stamp_to_sec


def _hand(types, hand="left", **over):
    kw = dict(release_probability=0.25, release_probability_chunk2=0.625, in_contact=True,
              force=12.5, force_trend=-0.125, contact_area=0.0625)
    return dg.hand_status(hand, types=types, **{**kw, **over})


def test_array_has_the_contract_statuses_and_keys(types, wire):
    statuses = [_hand(types, "left"), _hand(types, "right", in_contact=np.bool_(False)),
                dg.predictor_status(types=types, latency_ms=431.5, windows_dropped=np.int64(2),
                                    model="tiny", device="cpu")]
    msg = dg.diagnostic_array(statuses, types=types, stamp=1700000000.4)
    for decoded in [msg, *wire(msg)]:
        assert stamp_to_sec(decoded.header.stamp) == 1700000000.4
        got = dg.read_diagnostics(decoded)
        assert set(got) == {keys.DIAG_LEFT, keys.DIAG_RIGHT, keys.DIAG_PREDICTOR}
        left, right, pred = got[keys.DIAG_LEFT], got[keys.DIAG_RIGHT], got[keys.DIAG_PREDICTOR]
        assert list(left.values) == list(keys.DIAG_HAND_KEYS)
        assert list(pred.values) == list(keys.DIAG_PREDICTOR_KEYS)
        assert (left.level, left.level_name, left.message) == (0, "ok", "ok")
        assert left.hardware_id == keys.PRESSURE_FRAME_ID["left"]
        assert left.number("release_probability") == 0.25
        assert left.number("release_probability_chunk2") == 0.625
        assert left.values["in_contact"] == "true" and right.values["in_contact"] == "false"
        assert left.flag("in_contact") is True and right.flag("in_contact") is False
        assert left.number("force") == 12.5 and left.number("force_trend") == -0.125
        assert left.number("contact_area") == 0.0625
        assert pred.values == {"latency_ms": "431.5", "windows_dropped": "2", "model": "tiny",
                               "device": "cpu"}
        assert pred.level == 0


def test_hand_warns_when_data_missing_or_stale(types):
    st = _hand(types, problems=["pressure missing in 4 of 13 frames", "", "stale: 2.0 s"],
               release_probability=None, in_contact=None, extra={"pressure_missing": 4})
    got = dg.read_diagnostics(dg.diagnostic_array([st], types=types, stamp=0.0))[keys.DIAG_LEFT]
    assert got.level_name == "warn"
    assert got.message == "pressure missing in 4 of 13 frames; stale: 2.0 s"
    assert got.values["release_probability"] == "nan" and got.flag("in_contact") is None
    assert got.values["pressure_missing"] == "4"


def test_predictor_levels(types):
    def level(**kw):
        st = dg.predictor_status(types=types, latency_ms=None, windows_dropped=0, model="m",
                                 device="cuda:0", **kw)
        return dg.read_diagnostics(dg.diagnostic_array([st], types=types, stamp=0.0))[
            keys.DIAG_PREDICTOR]

    assert level().level_name == "ok"
    warn = level(warnings=["glove/left/pressure: Image.height: 20 != 21"])
    assert warn.level_name == "warn" and "Image.height" in warn.message
    err = level(errors=["model failed: CUDA out of memory"], warnings=["no joints"])
    assert err.level_name == "error"
    assert err.message == "model failed: CUDA out of memory; no joints"
    assert err.values["latency_ms"] == "nan" and err.values["device"] == "cuda:0"


def test_bad_probability_and_hand_are_refused(types):
    with pytest.raises(ValueError, match=r"release_probability must be in \[0, 1\]"):
        _hand(types, release_probability=1.5)
    with pytest.raises(ValueError, match="hand must be one of"):
        _hand(types, "middle")


def test_reader_errors_name_the_key(types):
    st = _hand(types)
    got = dg.read_diagnostics(dg.diagnostic_array([st], types=types, stamp=0.0))[keys.DIAG_LEFT]
    with pytest.raises(MessageError, match=r"no key 'latency_ms'"):
        got.number("latency_ms")
    with pytest.raises(MessageError, match=r"values\[force\]"):
        got.flag("force")

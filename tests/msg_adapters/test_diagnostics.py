"""DiagnosticArray builders: the contract's statuses (revision 2 names), keys, levels and values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dtwm_msg_adapters import contract as C
from dtwm_msg_adapters import diagnostics as dg
from dtwm_msg_adapters.contact import HandContact
from dtwm_msg_adapters.types import MessageError, stamp_to_sec

NODE = "/robot1/dtwm_predictor"


def _contact(hand="left", **over):
    kw = dict(release_probability=0.25, release_probability_chunk2=0.625, in_contact=True,
              force=12.5, force_trend=-0.125, contact_area=0.0625)
    return HandContact(hand=hand, **{**kw, **over})


def _pred(types, **kw):
    args = dict(state=C.STATE_PREDICTING, latency_ms=None, windows_dropped=0, model="m",
                device="cuda:0")
    return dg.predictor_status(NODE, types=types, **{**args, **kw})


def _read(types, st):
    return dg.read_diagnostics(dg.diagnostic_array([st], types=types, stamp=0.0))[st.name]


def test_array_has_the_contract_statuses_and_keys(types, wire):
    statuses = [dg.hand_status(NODE, _contact("left"), types=types),
                dg.hand_status(NODE, _contact("right", in_contact=np.bool_(False)), types=types),
                _pred(types, latency_ms=431.5, windows_dropped=np.int64(2), model="tiny",
                      device="cpu")]
    msg = dg.diagnostic_array(statuses, types=types, stamp=1700000000.4)
    for decoded in [msg, *wire(msg)]:
        assert stamp_to_sec(decoded.header.stamp) == 1700000000.4
        got = dg.read_diagnostics(decoded)
        assert set(got) == {f"{NODE}: left hand", f"{NODE}: right hand", f"{NODE}: predictor"}
        tasks = dg.by_task(got)
        left, right, pred = tasks["left hand"], tasks["right hand"], tasks["predictor"]
        assert list(left.values) == list(C.DIAG_HAND_KEYS)
        assert list(pred.values) == list(C.DIAG_PREDICTOR_KEYS)
        assert (left.level, left.level_name, left.message) == (0, "ok", "ok")
        assert left.hardware_id == "left_glove" and pred.hardware_id == C.PREDICTOR_HARDWARE_ID
        assert left.number("release_probability") == 0.25
        assert left.number("release_probability_chunk2") == 0.625
        assert left.flag("in_contact") is True and right.flag("in_contact") is False
        assert left.number("force") == 12.5 and left.number("force_trend") == -0.125
        assert left.number("contact_area") == 0.0625
        assert pred.values == {"latency_ms": "431.5", "windows_dropped": "2", "model": "tiny",
                               "device": "cpu", "state": "predicting"}
        assert (pred.level, pred.message) == (0, "predicting")


def test_two_namespaces_never_share_a_status_name(types):
    a = dg.hand_status("/robot1/dtwm_predictor", _contact(), types=types)
    b = dg.hand_status("/robot2/dtwm_predictor", _contact(), types=types)
    assert a.name != b.name
    both = dg.read_diagnostics(dg.diagnostic_array([a, b], types=types, stamp=0.0))
    with pytest.raises(ValueError, match="several nodes"):
        dg.by_task(both)
    assert set(dg.by_task(both, "/robot2/dtwm_predictor")) == {"left hand"}
    with pytest.raises(ValueError, match="fully qualified"):
        C.status_name("dtwm_predictor", "predictor")


def test_hand_warns_when_data_missing_or_stale(types):
    st = dg.hand_status(NODE, HandContact.unknown("left"), types=types,
                        problems=["pressure missing in 4 of 13 frames", "", "stale: 2.0 s"],
                        extra={"pressure_missing": 4})
    got = _read(types, st)
    assert got.level_name == "warn"
    assert got.message == "pressure missing in 4 of 13 frames; stale: 2.0 s"
    assert got.values["release_probability"] == "nan" and got.flag("in_contact") is None
    assert got.values["pressure_missing"] == "4"


def test_predictor_levels(types):
    assert _read(types, _pred(types)).level_name == "ok"
    warn = _read(types, _pred(types, warnings=["glove/left/pressure: Image.height: 20 != 21"]))
    assert warn.level_name == "warn" and "Image.height" in warn.message
    err = _read(types, _pred(types, errors=["model failed: CUDA out of memory"],
                             warnings=["no joints"]))
    assert err.level_name == "error"
    assert err.message == "model failed: CUDA out of memory; no joints"
    assert err.values["latency_ms"] == "nan" and err.values["device"] == "cuda:0"
    with pytest.raises(ValueError, match="state must be one of"):
        _pred(types, state="sleeping")


def test_bad_contact_values_are_refused():
    with pytest.raises(ValueError, match=r"release_probability \(left\) must be in \[0, 1\]"):
        _contact(release_probability=1.5)
    with pytest.raises(ValueError, match="must be finite or NaN"):
        _contact(force=math.inf)
    with pytest.raises(ValueError, match="hand must be one of"):
        _contact("middle")


def test_reader_errors_name_the_key(types):
    got = _read(types, dg.hand_status(NODE, _contact(), types=types))
    with pytest.raises(MessageError, match=r"no key 'latency_ms'"):
        got.number("latency_ms")
    with pytest.raises(MessageError, match=r"values\[force\]"):
        got.flag("force")

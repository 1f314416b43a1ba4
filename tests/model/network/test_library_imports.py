"""model/network/library_imports.py: the libraries imported without torch._dynamo, which loads
for real when it is used; the bundled default predicts the same bytes both ways.

Each way runs in a fresh interpreter (imports happen once per process, and this one may already
hold torch._dynamo): one for the stand-in way, its checks and its prediction, one for the
prediction with the real torch._dynamo."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]

PREDICT = r"""
import hashlib, json, sys
import torch


def predict():
    from dtwm_data.clip_window import window_from_clip
    from dtwm_model.inference.predictor import Predictor
    from tests.model.pipeline_factory import make_sample
    p = Predictor.from_checkpoint(None, num_inference_steps=2)
    pred = p.predict(window_from_clip(make_sample(0)), generator=torch.Generator().manual_seed(0))
    return {"sha256": hashlib.sha256(pred.frames.tobytes()).hexdigest(),
            "dynamo": "torch._dynamo" in sys.modules}
"""

# The stand-in way in one interpreter: predict, then probe what the stand-ins refuse and forward
# (which loads the real torch._dynamo, so it comes last).
IMPORTS = PREDICT + r"""
import types
from dtwm_model.network import library_imports as L
out = {"after_import": [m for m in ("torch._dynamo", "torch._inductor", "triton")
                        if m in sys.modules]}
out["stand_ins_held"] = sorted(
    f"{name}.{key}" for name, mod in list(sys.modules.items())
    for key, value in list(getattr(mod, "__dict__", {}).items())
    if isinstance(value, L._StandIn))
out["torch_attr"] = "_dynamo" in torch.__dict__
out.update(predict())  # the stand-in way's bytes, before anything below loads the real dynamo
with L.compiler_free_imports():  # still open: any other name is refused, loudly
    import torch._dynamo as d
    try:
        d.optimize
    except AttributeError as e:
        out["refused_name"] = str(e)
    try:
        import torch._dynamo.eval_frame  # noqa: F401
    except ImportError as e:
        out["refused_module"] = str(e)
from transformers import masking_utils
mode = masking_utils.TransformGetItemToIndex()   # the forwarder: the real class, loaded now
import torch._dynamo._trace_wrapped_higher_order_op as real
out["forwarded_class"] = type(mode) is real.TransformGetItemToIndex
import importlib
roi_align = importlib.import_module("torchvision.ops.roi_align")
out["forwarded_function"] = roi_align.is_compile_supported("cpu") == \
    torch._dynamo.utils.is_compile_supported("cpu")
out["real_dynamo"] = hasattr(sys.modules["torch._dynamo"], "optimize")
print(json.dumps(out))
"""


def _child(code: str, full: bool = False) -> dict:
    env = {**os.environ, "DTWM_FULL_IMPORTS": "1" if full else "0"}
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def stand_in_way() -> dict:
    return _child(IMPORTS)


def test_libraries_import_without_dynamo_and_it_loads_for_real_when_used(stand_in_way):
    out = stand_in_way
    assert out["after_import"] == []  # no torch._dynamo, inductor or triton
    assert out["stand_ins_held"] == [] and out["torch_attr"] is False
    assert "torch._dynamo.optimize" in out["refused_name"]
    assert "torch._dynamo.eval_frame" in out["refused_module"]
    assert out["forwarded_class"] and out["forwarded_function"] and out["real_dynamo"]


@pytest.mark.slow
def test_the_bundled_default_predicts_the_same_bytes_both_ways(stand_in_way):
    new, main = stand_in_way, _child(PREDICT + "print(json.dumps(predict()))", full=True)
    assert new["sha256"] == main["sha256"]
    assert new["dynamo"] is False and main["dynamo"] is True  # what the saving comes from


def test_the_benchmark_names_the_switch():
    from benchmarks import node_memory
    from dtwm_model.network import library_imports

    assert node_memory.FULL_IMPORTS_ENV == library_imports.FULL_IMPORTS_ENV

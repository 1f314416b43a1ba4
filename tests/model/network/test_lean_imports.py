"""model/network/lean_imports.py: hidden packages are not found (by imports or by the libraries'
availability checks), everything else is, and ``DTWM_FULL_IMPORTS=1`` hides nothing.

Each case runs in a fresh interpreter: hiding changes the process's import machinery for good.
That the model process hides them, and predicts the same bytes, is checked in
``tests/dtwm_ros/test_model_process.py``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

PROBE = r"""
import importlib.metadata, importlib.util, json, sys
from dtwm_model.network.lean_imports import hide_unused_packages
out = {"hidden": list(hide_unused_packages())}
out["spec"] = {n: importlib.util.find_spec(n) is not None for n in ("torchvision", "scipy", "numpy")}
try:
    import scipy.stats  # noqa: F401
    out["import"] = "imported"
except ModuleNotFoundError as e:
    out["import"] = str(e)
out["version"] = importlib.metadata.version("torchvision")  # still installed, for what asks
import numpy  # noqa: F401  (the rest imports as before)
out["again"] = list(hide_unused_packages(("cv2",)))
print(json.dumps(out))
"""


def _run(code: str, *argv: str, timeout: float = 60, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *argv], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, **env})


def _printed(code: str, *argv: str, timeout: float = 60, **env) -> dict:
    """The JSON the probe ``code`` printed last, after it exited 0."""
    out = _run(code, *argv, timeout=timeout, **env)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_hidden_packages_are_not_found_and_the_rest_are():
    got = _printed(PROBE, DTWM_FULL_IMPORTS="0")
    assert got["hidden"] == ["torchvision", "scipy"]
    assert got["spec"] == {"torchvision": False, "scipy": False, "numpy": True}
    assert got["import"] == "No module named 'scipy'"
    assert got["version"]
    assert sorted(got["again"]) == ["cv2", "scipy", "torchvision"]  # one finder, widened


def test_full_imports_hides_nothing():
    got = _printed(PROBE, DTWM_FULL_IMPORTS="1")
    assert got["hidden"] == [] and got["import"] == "imported"
    assert got["spec"] == {"torchvision": True, "scipy": True, "numpy": True}


def test_hiding_a_package_already_imported_is_refused():
    code = ("import scipy\nfrom dtwm_model.network.lean_imports import hide_unused_packages\n"
            "hide_unused_packages()")
    out = _run(code, DTWM_FULL_IMPORTS="0")
    assert out.returncode == 1
    assert "['scipy'] already imported; hide them first" in out.stderr


DEFER_PROBE = r"""
import importlib.util, json, sys
from dtwm_model.network.lean_imports import deferred_packages, hide_unused_packages
hide_unused_packages()
with deferred_packages() as deferred:
    inside = {n: importlib.util.find_spec(n) is not None for n in ("peft", "transformers", "scipy")}
after = {n: importlib.util.find_spec(n) is not None for n in ("peft", "transformers", "scipy")}
import json as j2  # noqa: F401
with deferred_packages(("json", "peft")) as again:  # json is imported: nothing deferred
    pass
print(json.dumps({"deferred": list(deferred), "inside": inside, "after": after, "again": list(again)}))
"""


def test_deferred_packages_are_hidden_only_inside_the_block():
    got = _printed(DEFER_PROBE, DTWM_FULL_IMPORTS="0")
    assert got["deferred"] == ["peft", "transformers"]
    assert got["inside"] == {"peft": False, "transformers": False, "scipy": False}
    assert got["after"] == {"peft": True, "transformers": True, "scipy": False}  # scipy: for good
    assert got["again"] == []


LEAN_MODEL = r"""
import hashlib, json, sys
import torch
from dtwm_model.network.lean_imports import hide_unused_packages
hide_unused_packages()
from dtwm_ros.model_process import load_predictor
p = load_predictor(None, "cpu", 1, lean=sys.argv[1] == "lean")
loaded = {n: n in sys.modules for n in ("peft", "transformers")}
from benchmarks.gpu_check import random_window
w = random_window(p.cfg, hw=(120, 160))
frames = p.predict(w, generator=torch.Generator().manual_seed(0), out_hw=(96, 128)).frames
print(json.dumps({"loaded": loaded, "after": {n: n in sys.modules for n in ("peft", "transformers")},
                  "id": p.text.encoder_id, "misses": p.text.encoder_calls,
                  "frames": hashlib.sha256(frames.tobytes()).hexdigest()}))
"""


def test_the_lean_model_process_imports_neither_peft_nor_transformers_until_a_prompt_misses(tmp_path):
    """The bundled (dense) checkpoint loads without peft and transformers; the first prompt,
    missing from an empty cache, imports transformers to build the tiny encoder from the
    checkpoint, and a process with the cache warm never does. Every way predicts the same bytes
    under the same cache identity as a process that imports everything."""
    def run(way: str) -> dict:
        return _printed(LEAN_MODEL, way, timeout=180, DTWM_FULL_IMPORTS="0", DTWM_CACHE=str(tmp_path))

    cold, warm, full = run("lean"), run("lean"), run("full")
    assert cold["loaded"] == {"peft": False, "transformers": False}
    assert cold["misses"] == 1 and cold["after"]["transformers"] and not cold["after"]["peft"]
    assert warm["misses"] == 0 and warm["after"] == {"peft": False, "transformers": False}
    assert full["loaded"] == {"peft": True, "transformers": True} and full["misses"] == 0
    assert cold["frames"] == warm["frames"] == full["frames"]
    assert cold["id"] == warm["id"] == full["id"] == _eager_encoder_id(tmp_path)


def _eager_encoder_id(cache: Path) -> str:
    """The cache identity of the bundled tiny encoder built at once, as before it was lazy: a
    cache written then still serves."""
    from dtwm_model import checkpoint as ckpt
    from dtwm_model.network.text import PromptEncoder, build_tiny_umt5

    cfg = ckpt.read_config(ckpt.bundled_checkpoint())
    encoder = build_tiny_umt5(cfg.text)
    encoder.load_state_dict(ckpt.read_text_state(ckpt.bundled_checkpoint()))
    return PromptEncoder(cfg.text, encoder=encoder, cache_dir=cache).encoder_id

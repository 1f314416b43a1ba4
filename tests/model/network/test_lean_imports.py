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


def _run(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          timeout=60, env={**os.environ, **env})


def test_hidden_packages_are_not_found_and_the_rest_are():
    out = _run(PROBE, DTWM_FULL_IMPORTS="0")
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert got["hidden"] == ["torchvision", "scipy"]
    assert got["spec"] == {"torchvision": False, "scipy": False, "numpy": True}
    assert got["import"] == "No module named 'scipy'"
    assert got["version"]
    assert sorted(got["again"]) == ["cv2", "scipy", "torchvision"]  # one finder, widened


def test_full_imports_hides_nothing():
    out = _run(PROBE, DTWM_FULL_IMPORTS="1")
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert got["hidden"] == [] and got["import"] == "imported"
    assert got["spec"] == {"torchvision": True, "scipy": True, "numpy": True}


def test_hiding_a_package_already_imported_is_refused():
    code = ("import scipy\nfrom dtwm_model.network.lean_imports import hide_unused_packages\n"
            "hide_unused_packages()")
    out = _run(code, DTWM_FULL_IMPORTS="0")
    assert out.returncode == 1
    assert "['scipy'] already imported; hide them first" in out.stderr

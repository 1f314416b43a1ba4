"""The package installs the way ROS 2 tools expect: ament index marker, package.xml, and
``lib/dtwm_ros/<exe>`` that ``ros2 run`` resolves — from the venv (pip), from a plain
``pip install --prefix`` and from a colcon build."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXECUTABLES = ("predictor", "replay", "planner_listener")


def _ros2run_resolve(prefix_path: str, package: str, executable: str) -> str:
    """Resolve an executable exactly as ros2run does (ros2run.api.get_executable_path):
    package prefix from the ament index, then ``<prefix>/lib/<package>/<executable>``."""
    code = (
        "import os, sys\n"
        "from ament_index_python.packages import get_package_prefix\n"
        f"prefix = get_package_prefix({package!r})\n"
        f"base = os.path.join(prefix, 'lib', {package!r})\n"
        "exes = [f for f in os.listdir(base) if os.access(os.path.join(base, f), os.X_OK)]\n"
        f"assert {executable!r} in exes, exes\n"
        f"print(os.path.join(base, {executable!r}))\n"
    )
    env = dict(os.environ, AMENT_PREFIX_PATH=prefix_path)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def _run_help(path: str, env_extra: dict[str, str] | None = None) -> str:
    env = dict(os.environ, **(env_extra or {}))
    out = subprocess.run([path, "--help"], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, f"{path} --help failed:\n{out.stdout}\n{out.stderr}"
    return out.stdout


# import name -> requirements.txt distribution, for the libraries without a rosdep key
PIP_ONLY = {"torch": "torch", "torchvision": "torchvision", "diffusers": "diffusers",
            "transformers": "transformers", "peft": "peft", "accelerate": "accelerate",
            "safetensors": "safetensors", "sentencepiece": "sentencepiece",
            "rosbags": "rosbags", "lpips": "lpips"}
ROSDEP = {"numpy": "python3-numpy", "cv2": "python3-opencv", "yaml": "python3-yaml",
          "scipy": "python3-scipy", "sklearn": "python3-sklearn", "skimage": "python3-skimage",
          "matplotlib": "python3-matplotlib", "tqdm": "python3-tqdm"}
SOURCES = ("dtwm_ros", "data", "model", "msg_adapters", "bags", "evaluation")


def _third_party_imports() -> set[str]:
    """Top-level modules the installed packages import that are neither stdlib nor ours."""
    import ast

    found = set()
    for folder in SOURCES:
        for path in (ROOT / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Import):
                    found.update(a.name.split(".")[0] for a in node.names)
                elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                    found.add(node.module.split(".")[0])
    return {m for m in found if m not in sys.stdlib_module_names and not m.startswith("dtwm_")}


def test_package_xml_declares_every_runtime_dependency():
    import xml.etree.ElementTree as ET

    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    deps = {e.text for e in root.iter("exec_depend")}
    requirements = (ROOT / "requirements.txt").read_text()
    missing = []
    for module in sorted(_third_party_imports()):
        if module in ROSDEP:
            ok = ROSDEP[module] in deps
        elif module in PIP_ONLY:
            ok = PIP_ONLY[module] in requirements and PIP_ONLY[module] in (
                ROOT / "package.xml").read_text()  # named in the pip-installed comment
        else:  # a ROS package: its own name is the rosdep key
            ok = module in deps
        if not ok:
            missing.append(module)
    # deepspeed / pyarrow are optional (training offload, a data-loader fast path)
    assert set(missing) <= {"deepspeed", "pyarrow"}, missing
    assert root.find("export/build_type").text == "ament_python"


@pytest.mark.parametrize("exe", EXECUTABLES)
def test_venv_install_resolves_like_ros2_run(exe):
    marker = Path(sys.prefix, "share/ament_index/resource_index/packages/dtwm_ros")
    assert marker.is_file(), "ament index marker missing from the venv (run make venv)"
    path = _ros2run_resolve(sys.prefix, "dtwm_ros", exe)
    assert Path(path).parent == Path(sys.prefix, "lib", "dtwm_ros")
    assert "usage" in _run_help(path).lower()


def test_plain_pip_prefix_install(tmp_path):
    prefix = tmp_path / "prefix"
    subprocess.run(
        # --ignore-installed: never uninstall the developer's editable install from the venv.
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
         "--ignore-installed", "--no-compile", "--prefix", str(prefix), str(ROOT)],
        check=True, timeout=300,
    )
    site = next(prefix.glob("lib/python3*/site-packages"))
    assert (site / "dtwm_data" / "maps" / "pressure_position_mapping_left.json").is_file()
    path = _ros2run_resolve(str(prefix), "dtwm_ros", "replay")
    # The launcher falls back to python3 on PATH when the prefix has no interpreter.
    env = {"PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
           "PYTHONPATH": str(site)}
    assert "usage" in _run_help(path, env).lower()


def _source_copy(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    for rel in files:
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def test_colcon_build_install_tree(tmp_path):
    colcon = Path(sys.executable).parent / "colcon"
    if not colcon.exists():
        pytest.fail("colcon is part of requirements-dev.txt; the venv lacks it")
    src = tmp_path / "ws" / "src" / "dtwm_ros"
    _source_copy(src)
    ws = tmp_path / "ws"
    out = subprocess.run([str(colcon), "build", "--base-paths", "src"], cwd=ws,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    install = ws / "install" / "dtwm_ros"
    assert (install / "share/ament_index/resource_index/packages/dtwm_ros").is_file()
    assert (install / "share/dtwm_ros/package.xml").is_file()
    site = next(install.glob("lib/python3*/site-packages"))
    # colcon's generated setup script does not set AMENT_PREFIX_PATH here: set it ourselves.
    for exe in EXECUTABLES:
        path = _ros2run_resolve(str(install), "dtwm_ros", exe)
        assert "usage" in _run_help(path, {"PYTHONPATH": str(site)}).lower()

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
EXECUTABLES = ("predictor", "replay", "planner_listener", "foxglove_bridge")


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


# import name -> distribution pinned in requirements-colcon.txt: no rosdep key exists (checked
# against ros/rosdistro rosdep/python.yaml, see package.xml)
PIP_ONLY = {"diffusers": "diffusers", "peft": "peft", "accelerate": "accelerate",
            "safetensors": "safetensors", "sentencepiece": "sentencepiece", "lpips": "lpips"}
# import name -> rosdep key (rosdistro rosdep/python.yaml; the -pip keys run pip)
ROSDEP = {"numpy": "python3-numpy", "cv2": "python3-opencv", "yaml": "python3-yaml",
          "scipy": "python3-scipy", "sklearn": "python3-sklearn", "skimage": "python3-skimage",
          "matplotlib": "python3-matplotlib", "tqdm": "python3-tqdm",
          "torch": "python3-pytorch-pip", "torchvision": "python3-pytorch-pip",
          "transformers": "python3-transformers-pip", "rosbags": "python3-rosbags-pip"}
# optional import -> (its requirements file, distribution): no rosdep key, not in package.xml
OPTIONAL = {"deepspeed": ("requirements-deepspeed.txt", "deepspeed"),
            "foxglove": ("requirements-foxglove.txt", "foxglove-sdk")}
SOURCES = ("dtwm_ros", "data", "model", "msg_adapters", "bags", "evaluation", "launch")


def _third_party_imports() -> set[str]:
    """Top-level modules the installed packages (and launch files) import that are neither
    stdlib nor ours."""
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


def _requirement_names(path: Path) -> list[str]:
    """Distribution names a requirements file pins itself (not through ``-r``)."""
    import re

    names = []
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line and not line.startswith("-"):
            names.append(re.split(r"[\[=<>~! ]", line, maxsplit=1)[0].lower())
    return names


def test_package_xml_declares_every_runtime_dependency():
    import xml.etree.ElementTree as ET

    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    deps = {e.text for e in root.iter("exec_depend")}
    xml_text = (ROOT / "package.xml").read_text()
    colcon = _requirement_names(ROOT / "requirements-colcon.txt")
    missing = []
    for module in sorted(_third_party_imports()):
        if module in ROSDEP:
            ok = ROSDEP[module] in deps
        elif module in PIP_ONLY:  # pinned for the colcon route, named in the comment
            ok = PIP_ONLY[module] in colcon and PIP_ONLY[module] in xml_text
        elif module in OPTIONAL:
            file, dist = OPTIONAL[module]
            ok = dist in _requirement_names(ROOT / file)
        else:  # a ROS package: its own name is the rosdep key
            ok = module in deps
        if not ok:
            missing.append(module)
    # pyarrow is an optional fast path of the data loader, installed by nothing
    assert set(missing) <= {"pyarrow"}, missing
    assert {"launch_ros", "ros2launch"} <= deps
    assert root.find("export/build_type").text == "ament_python"


def test_requirements_split_has_one_home_per_pin():
    """requirements-colcon.txt (the apt-Jazzy route) has no ros-jazzy-* wheel; requirements.txt
    reads it; no distribution is pinned in two files."""
    colcon = _requirement_names(ROOT / "requirements-colcon.txt")
    assert colcon and not [n for n in colcon if n.startswith("ros-")], colcon
    assert "-r requirements-colcon.txt" in (ROOT / "requirements.txt").read_text()
    seen: dict[str, str] = {}
    for file in sorted(ROOT.glob("requirements*.txt")):
        for name in _requirement_names(file):
            assert name not in seen, f"{name} pinned in {seen.get(name)} and {file.name}"
            seen[name] = file.name
    # whatever rosdep supplies (a key in package.xml) is not pinned for the colcon route
    assert not set(colcon) & {"torch", "torchvision", "transformers", "rosbags", "numpy"}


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


def _colcon_env(install: Path) -> dict[str, str]:
    """The environment ``source install/dtwm_ros/share/dtwm_ros/local_setup.sh`` gives, read
    from colcon's .dsv hook files (a symlink install adds the build folder to PYTHONPATH)."""
    env: dict[str, list[str]] = {}

    def read(dsv: Path) -> None:
        for line in dsv.read_text().splitlines():
            kind, _, rest = line.partition(";")
            name, _, value = rest.partition(";")
            if kind == "source" and name.endswith(".dsv"):
                read((install / name).resolve())
            elif kind.startswith("prepend"):
                path = str(install / value) if value else str(install)
                env.setdefault(name, []).insert(0, path)

    read(install / "share/dtwm_ros/package.dsv")
    return {name: os.pathsep.join(paths) for name, paths in env.items()}


@pytest.fixture(scope="module", params=["copy", "symlink"])
def colcon_build(request, tmp_path_factory):
    """One ``colcon build`` per mode (plain and ``--symlink-install``) for this module."""
    colcon = Path(sys.executable).parent / "colcon"
    if not colcon.exists():
        pytest.fail("colcon is part of requirements-dev.txt; the venv lacks it")
    ws = tmp_path_factory.mktemp(f"ws_{request.param}")
    src = ws / "src" / "dtwm_ros"
    _source_copy(src)
    cmd = [sys.executable, str(colcon), "build", "--base-paths", "src"]
    if request.param == "symlink":
        cmd.append("--symlink-install")
    out = subprocess.run(cmd, cwd=ws, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    return request.param, ws


def test_colcon_build_install_tree(colcon_build):
    mode, ws = colcon_build
    install = ws / "install" / "dtwm_ros"
    assert (install / "share/ament_index/resource_index/packages/dtwm_ros").is_file()
    assert (install / "share/dtwm_ros/package.xml").is_file()
    assert (install / "share/dtwm_ros/config/predictor.yaml").is_file()
    assert (install / "share/dtwm_ros/launch/predictor.launch.py").is_file()
    env = _colcon_env(install)
    for exe in EXECUTABLES:
        path = _ros2run_resolve(env["AMENT_PREFIX_PATH"], "dtwm_ros", exe)
        assert "usage" in _run_help(path, {"PYTHONPATH": env["PYTHONPATH"]}).lower()
    # where the installed code comes from: the source itself (symlinks) or a copy of it
    where = subprocess.run(
        [sys.executable, "-c", "import dtwm_ros, dtwm_data; print(dtwm_ros.__file__); "
         "print(dtwm_data.__file__)"], capture_output=True, text=True, check=True,
        env=dict(os.environ, PYTHONPATH=env["PYTHONPATH"]), cwd=ws).stdout.split()
    src = ws / "src" / "dtwm_ros"
    for module_file, folder in zip(where, ("dtwm_ros", "data")):
        resolved = Path(module_file).resolve()
        assert str(resolved).startswith(str(ws)), module_file  # not the venv's own install
        if mode == "symlink":
            assert resolved == (src / folder / "__init__.py").resolve(), module_file
        else:
            assert not str(resolved).startswith(str(src)), module_file
    if mode == "symlink":
        assert (install / "share/dtwm_ros/config/predictor.yaml").resolve() == (
            src / "config/predictor.yaml").resolve()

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


def test_package_xml_declares_ros_dependencies():
    text = (ROOT / "package.xml").read_text()
    assert '<package format="3">' in text
    for dep in ("rclpy", "sensor_msgs", "geometry_msgs", "std_msgs", "diagnostic_msgs"):
        assert f"<exec_depend>{dep}</exec_depend>" in text
    assert "<build_type>ament_python</build_type>" in text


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

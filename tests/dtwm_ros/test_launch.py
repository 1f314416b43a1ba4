"""launch/predictor.launch.py, checked statically: launch_ros is not installable here (it comes
with a ROS install: ``exec_depend`` in package.xml), so the file is parsed, not run.

What is checked: it parses; it declares the arguments the README documents; every
``package``/``executable`` it names is this package and one of setup.py's entry points; the
files it takes from the package share exist and are installed there (setup.py data_files); the
parameter file and every parameter it passes the predictor load with the node."""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ROOT / "launch" / "predictor.launch.py"
DOCUMENTED = {"namespace", "params_file", "dds_profile", "autostart", "camera_qos",
              "camera_transport", "bag", "rate", "use_sim_time", "planner_listener",
              "foxglove", "foxglove_port"}


def _tree() -> ast.Module:
    return ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))


def _literal(tree: ast.Module, name: str):
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == name
                                                for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError(f"{name} not assigned at module level in {LAUNCH}")


def _calls(tree: ast.Module, func: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, "id", getattr(n.func, "attr", None)) == func]


def _kw(call: ast.Call, name: str):
    for kw in call.keywords:
        if kw.arg == name:
            return kw.value
    return None


def _setup_executables() -> dict[str, str]:
    tree = ast.parse((ROOT / "setup.py").read_text())
    return _literal(tree, "EXECUTABLES")


def test_launch_file_parses_and_declares_the_documented_arguments():
    tree = _tree()
    assert {"generate_launch_description"} <= {f.name for f in tree.body
                                               if isinstance(f, ast.FunctionDef)}
    args = _literal(tree, "ARGUMENTS")
    assert set(args) == DOCUMENTED
    assert all(isinstance(d, str) and d for _, d in args.values())  # each has a description
    readme = (ROOT / "README.md").read_text()
    missing = [a for a in args if f"{a}:=" not in readme]
    assert not missing, f"launch arguments the README does not show: {missing}"


def test_nodes_are_this_packages_entry_points():
    tree = _tree()
    assert _literal(tree, "PACKAGE") == "dtwm_ros"
    exes = _setup_executables()
    calls = _calls(tree, "LifecycleNode") + _calls(tree, "Node")
    named = {}
    for call in calls:
        assert isinstance(_kw(call, "package"), ast.Name)  # PACKAGE
        exe = ast.literal_eval(_kw(call, "executable"))
        assert exe in exes, (exe, sorted(exes))
        named[exe] = call
    assert set(named) == {"predictor", "replay", "planner_listener", "foxglove_bridge"}
    # the predictor is the managed node, named as the contract names it
    (life,) = _calls(tree, "LifecycleNode")
    assert ast.literal_eval(_kw(life, "executable")) == "predictor"
    assert ast.literal_eval(_kw(life, "name")) == "dtwm_predictor"
    # replay publishes /clock
    assert "'--clock'" in ast.unparse(_kw(named["replay"], "arguments"))


def test_share_files_exist_and_are_installed():
    text = LAUNCH.read_text()
    for rel in ("config/predictor.yaml", "config/fastdds_camera.xml"):
        parts = rel.split("/")
        assert f'"{parts[0]}", "{parts[1]}"' in text, rel
        assert (ROOT / rel).is_file(), rel
    ET.parse(ROOT / "config/fastdds_camera.xml")  # well-formed XML
    setup = (ROOT / "setup.py").read_text()
    assert 'f"share/{PACKAGE}/launch", _glob("launch", (".launch.py",))' in setup
    assert '_glob("config", (".yaml", ".xml"))' in setup


@pytest.mark.ros
def test_params_file_and_launch_parameters_load_with_the_node():
    """The predictor starts with the params file the launch passes plus the launch's own
    parameter values (use_sim_time, camera_qos ...) and reports them as set."""
    rclpy = pytest.importorskip("rclpy")
    from rclpy.parameter import Parameter

    from dtwm_ros.predictor_node import PredictorNode

    context = rclpy.Context()
    rclpy.init(context=context, args=["--ros-args", "--params-file",
                                      str(ROOT / "config/predictor.yaml")])
    overrides = [Parameter("use_sim_time", value=True), Parameter("autostart", value=False),
                 Parameter("camera_qos", value="sensor_data"),
                 Parameter("camera_transport", value="compressed")]
    node = PredictorNode(context=context, parameter_overrides=overrides)
    try:
        for p in overrides:
            assert node.get_parameter(p.name).value == p.value
        assert node.get_parameter("camera_depth").value == 5  # from the file
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)

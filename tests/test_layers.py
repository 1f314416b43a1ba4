"""The layer contract of docs/ARCHITECTURE.md ("may import"), checked on the source with ast.

Every import statement of every package module is read (module level and inside functions
alike: a lazy import is still a dependency) and its top-level name checked against the table
below, which is the one in docs/ARCHITECTURE.md. All imports between our own modules, function-level
ones included, must form no cycle: a module-level cycle breaks whichever module is imported
first, and a function-level one is a circle merely hidden from the import system.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"dtwm_data": "data", "dtwm_model": "model", "dtwm_msg_adapters": "msg_adapters",
           "dtwm_bags": "bags", "dtwm_eval": "evaluation", "dtwm_ros": "dtwm_ros"}
ROS = {"rclpy", "std_msgs", "sensor_msgs", "geometry_msgs", "diagnostic_msgs", "trajectory_msgs",
       "visualization_msgs", "lifecycle_msgs", "rcl_interfaces", "builtin_interfaces",
       "ament_index_python", "launch", "launch_ros", "rosidl_runtime_py", "std_srvs"}

# The "may import" column of docs/ARCHITECTURE.md (besides the standard library).
MAY_IMPORT = {
    "dtwm_data": {"numpy", "cv2", "sklearn", "tqdm"},
    "dtwm_model": {"torch", "diffusers", "transformers", "peft", "accelerate", "safetensors",
                   "deepspeed", "numpy", "cv2", "tqdm", "dtwm_data"},
    "dtwm_msg_adapters": {"numpy", "cv2", "rosbags", "dtwm_data"},
    "dtwm_bags": {"rosbags", "numpy", "tqdm", "dtwm_msg_adapters", "dtwm_data"},
    "dtwm_eval": {"numpy", "scipy", "cv2", "lpips", "torch", "matplotlib", "pyarrow",
                  "accelerate", "tqdm", "dtwm_data", "dtwm_model"},
    "dtwm_ros": None,  # everything; ROS packages only in the node modules below
}
# Narrower rules inside a package: (importer, imported package) -> modules allowed to do it.
ONLY_IN = {
    ("dtwm_eval", "dtwm_model"): {"dtwm_eval.evaluate", "dtwm_eval.commands.eval"},
}
ONLY_FROM: dict[tuple[str, str], set[str]] = {}
ROS_NODE_MODULES = {f"dtwm_ros.{m}" for m in (
    "predictor_node", "wiring", "self_eval_node", "replay_node", "planner_listener",
    "prediction_recorder", "spin", "demo", "foxglove_bridge", "qos_check")}


def _modules():
    """(module name, path) of every package module."""
    for package, folder in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            yield ".".join([package, *parts]), path


def _type_checking_only(tree) -> set[int]:
    """Import nodes inside ``if TYPE_CHECKING:``: read by type checkers, never run."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return out


def _imports(module: str, path: Path, runtime_only: bool = False):
    """(imported absolute module name, at module level?) of every import in ``path``
    (``runtime_only``: leaving out the type-checking-only ones)."""
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    top_level = {id(n) for n in _module_level(tree)}
    skip = _type_checking_only(tree) if runtime_only else set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, id(node) in top_level
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                # ``from pkg import sub`` imports the submodule pkg.sub when there is one
                yield f"{base}.{alias.name}", id(node) in top_level


def _module_level(tree):
    """Import nodes that run when the module is imported (not inside a def or class)."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        stack.extend(ast.iter_child_nodes(node))


MODULES = dict(_modules())


def _our_module(name: str, modules: dict[str, Path] = MODULES) -> str | None:
    """The longest prefix of ``name`` that is one of our modules."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def _shown(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else path.name


def _violations(modules: dict[str, Path] = MODULES) -> list[str]:
    out = []
    std = set(sys.stdlib_module_names) | {"__future__"}
    for module, path in modules.items():
        package = module.split(".")[0]
        allowed = MAY_IMPORT[package]
        for name, _ in _imports(module, path):
            top = name.split(".")[0]
            if top in std or top == package:
                continue
            where = f"{_shown(path)}: imports {name}"
            if top in ROS and package == "dtwm_ros" and module not in ROS_NODE_MODULES:
                out.append(f"{where} (ROS only in the node modules)")
            elif top in ROS and package != "dtwm_ros":
                out.append(f"{where} (ROS only in dtwm_ros)")
            elif allowed is not None and top not in allowed and top not in ROS:
                out.append(f"{where} (not in {package}'s may-import list)")
            elif (package, top) in ONLY_IN and module not in ONLY_IN[(package, top)]:
                out.append(f"{where} (only {sorted(ONLY_IN[(package, top)])} may)")
            elif (package, top) in ONLY_FROM and _our_module(name) not in ONLY_FROM[(package, top)]:
                out.append(f"{where} (only from {sorted(ONLY_FROM[(package, top)])})")
    return out


def test_no_package_imports_what_its_layer_may_not():
    assert _violations() == []


def _cycles(modules: dict[str, Path] = MODULES) -> list[str]:
    """Every import cycle among ``modules`` (module- and function-level imports alike; an
    ``if TYPE_CHECKING:`` import for annotations never runs, so it is no edge)."""
    graph = {m: set() for m in modules}
    for module, path in modules.items():
        for name, _ in _imports(module, path, runtime_only=True):
            target = _our_module(name, modules)
            if target is not None and target != module:
                graph[module].add(target)
    cycles, state = [], {}

    def visit(node, trail):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycles.append(" -> ".join(trail[trail.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt, trail + [nxt])
        state[node] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    return cycles


def test_no_import_cycles():
    assert _cycles() == []


@pytest.mark.parametrize("bad, why", [
    ("import torch\n", "dtwm_data's may-import"),
    ("def f():\n    import rclpy\n", "ROS only in dtwm_ros"),
])
def test_the_checker_finds_a_violation(bad, why, tmp_path):
    """The checker itself: a planted bad import in a data-layer module is reported."""
    path = tmp_path / "planted.py"
    path.write_text(bad)
    found = _violations({"dtwm_data.planted": path})
    assert len(found) == 1 and why in found[0] and "planted.py" in found[0]


@pytest.mark.parametrize("bad", ["from dtwm_eval.metrics import gaussian_blur_frames\n",
                                 "def f():\n    import dtwm_eval\n"])
def test_the_checker_refuses_a_model_import_of_evaluation(bad, tmp_path):
    path = tmp_path / "planted.py"
    path.write_text(bad)
    found = _violations({"dtwm_model.planted": path})
    assert len(found) == 1 and "dtwm_model's may-import" in found[0]


def test_the_checker_finds_a_function_level_circle(tmp_path):
    """A fake package whose a -> b import is at module level and b -> a inside a function."""
    (tmp_path / "a.py").write_text("from fake import b\n")
    (tmp_path / "b.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                   "    from fake import c\ndef f():\n    from . import a\n")
    (tmp_path / "c.py").write_text("from fake import b\n")  # b -> c is for annotations only
    fake = {"fake.a": tmp_path / "a.py", "fake.b": tmp_path / "b.py", "fake.c": tmp_path / "c.py"}
    assert _cycles(fake) == ["fake.a -> fake.b -> fake.a"]

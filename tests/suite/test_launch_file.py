"""launch/cdpr_stability.launch.py against the package it launches, read statically.

`launch` / `launch_ros` are not on PyPI (ROS_ON_PIP.md), so the file cannot be executed here; what
can go stale is checked from its syntax tree instead: every launched executable is one the package
installs for `ros2 run`, every parameter the file sets (and every parameter of config/params.yaml,
which it loads) is one that node declares, and every LaunchConfiguration has its DeclareLaunchArgument.
"""

from __future__ import annotations

import ast
import pathlib

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
LAUNCH = ROOT / "launch" / "cdpr_stability.launch.py"
DECLARERS = {"declare_float", "declare_int", "declare_value", "declare_parameter"}


def _call_name(call: ast.Call) -> str | None:
    f = call.func
    return f.id if isinstance(f, ast.Name) else getattr(f, "attr", None)


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and _call_name(n) == name]


def _keyword(call: ast.Call, key: str) -> ast.expr | None:
    return next((k.value for k in call.keywords if k.arg == key), None)


def _executables() -> dict[str, str]:
    """setup.py's EXECUTABLES (name -> module), read without running setup()."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "EXECUTABLES" for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError("setup.py has no EXECUTABLES table")


def _declared(module: str) -> set[str]:
    """Parameter names a node module declares (first string argument of every declare_* call)."""
    path = ROOT / pathlib.Path(*module.split(".")).with_suffix(".py")
    names = set()
    for call in ast.walk(ast.parse(path.read_text())):
        if isinstance(call, ast.Call) and _call_name(call) in DECLARERS:
            literal = [a.value for a in call.args if isinstance(a, ast.Constant) and isinstance(a.value, str)]
            assert literal, f"{path.name}:{call.lineno}: a parameter declared under a computed name"
            names.add(literal[0])
    return names


def _launched_nodes() -> list[dict]:
    """Every Node(...) of the launch file: executable, name, namespace and the literal parameter keys."""
    tree = ast.parse(LAUNCH.read_text())
    common = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "common" for t in node.targets):
            common = ast.literal_eval(node.value)
    out = []
    for call in _calls(tree, "Node"):
        params = _keyword(call, "parameters")
        keys = set()
        for item in params.elts if isinstance(params, ast.List) else []:
            if isinstance(item, ast.Dict):
                keys |= {k.value for k in item.keys if isinstance(k, ast.Constant)}
        out.append({"executable": ast.literal_eval(_keyword(call, "executable")),
                    "name": ast.literal_eval(_keyword(call, "name")),
                    "namespace": common.get("namespace"), "keys": keys, "line": call.lineno})
    return out


NODES = _launched_nodes()


def test_the_launch_file_starts_the_three_nodes_and_the_player():
    assert {n["executable"] for n in NODES} == {"plant", "monitor", "recorder", "scenario_player"}


@pytest.mark.parametrize("node", NODES, ids=lambda n: n["executable"])
def test_launched_executable_is_installed_for_ros2_run(node):
    exe = node["executable"]
    assert exe in _executables(), f"launch line {node['line']}: no executable {exe!r} in setup.py"
    assert (ROOT / "resource" / "ros2run" / exe).is_file(), f"no lib/cdpr_stability/{exe} wrapper"


@pytest.mark.parametrize("node", NODES, ids=lambda n: n["executable"])
def test_parameters_set_by_the_launch_file_are_declared(node):
    declared = _declared(_executables()[node["executable"]])
    assert node["keys"] <= declared, f"{node['executable']}: undeclared {sorted(node['keys'] - declared)}"


@pytest.mark.parametrize("node", NODES, ids=lambda n: n["executable"])
def test_params_yaml_section_matches_the_launched_node(node):
    params = yaml.safe_load((ROOT / "config" / "params.yaml").read_text())
    section = f"/{node['namespace']}/{node['name']}"
    assert section in params, f"config/params.yaml has no {section} (the launch file's node name)"
    keys = set(params[section]["ros__parameters"])
    declared = _declared(_executables()[node["executable"]])
    assert keys <= declared, f"{section}: undeclared {sorted(keys - declared)}"


def test_every_launch_configuration_is_declared():
    tree = ast.parse(LAUNCH.read_text())
    declared = {ast.literal_eval(c.args[0]) for c in _calls(tree, "DeclareLaunchArgument")}
    used = {ast.literal_eval(c.args[0]) for c in _calls(tree, "LaunchConfiguration")}
    assert used and used <= declared, f"undeclared launch arguments {sorted(used - declared)}"


def test_the_declaration_reader_sees_a_known_parameter():
    # guards the reader itself: an AST walk that found nothing would make the checks above vacuous
    assert {"omega0", "controller", "time_scale"} <= _declared("cdpr_stability.nodes.plant")
    assert "safety_margin" in _declared("cdpr_stability.nodes.monitor")

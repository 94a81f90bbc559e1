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


TREE = ast.parse(LAUNCH.read_text())


def _arguments() -> dict[str, str]:
    """Every DeclareLaunchArgument: name -> default value (literal, or the source text of an expression)."""
    out = {}
    for call in _calls(TREE, "DeclareLaunchArgument"):
        default = _resolve(_keyword(call, "default_value"))
        out[ast.literal_eval(call.args[0])] = (default.value if isinstance(default, ast.Constant)
                                               else ast.unparse(default))
    return out


def _resolve(expr: ast.expr | None) -> ast.expr | None:
    """A local variable of the launch file -> the expression assigned to it (once)."""
    if isinstance(expr, ast.Name):
        for node in ast.walk(TREE):
            if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == expr.id for t in node.targets):
                return node.value
    return expr


def _configuration(expr: ast.expr | None) -> str | None:
    """``LaunchConfiguration("x")`` (or a variable holding it) -> "x", anything else -> None."""
    expr = _resolve(expr)
    if isinstance(expr, ast.Call) and _call_name(expr) == "LaunchConfiguration":
        return ast.literal_eval(expr.args[0])
    return None


def _common() -> dict[str, ast.expr]:
    """The ``common`` keyword arguments every Node gets (``**common``)."""
    for node in ast.walk(TREE):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "common" for t in node.targets):
            return {k.value: v for k, v in zip(node.value.keys, node.value.values)}
    return {}


def _launched_nodes() -> list[dict]:
    """Every Node(...) of the launch file: executable, name, namespace (argument and its default), the
    literal parameter keys with their values, the params entries that are not dicts, the condition."""
    common = _common()
    namespace_argument = _configuration(common.get("namespace"))
    namespace = _arguments()[namespace_argument] if namespace_argument else ast.literal_eval(common["namespace"])
    out = []
    for call in _calls(TREE, "Node"):
        params = _keyword(call, "parameters")
        values, files = {}, []
        for item in params.elts if isinstance(params, ast.List) else []:
            if isinstance(item, ast.Dict):
                values |= {k.value: v for k, v in zip(item.keys, item.values) if isinstance(k, ast.Constant)}
            else:
                files.append(item)
        out.append({"executable": ast.literal_eval(_keyword(call, "executable")),
                    "name": ast.literal_eval(_keyword(call, "name")), "namespace": namespace,
                    "namespace_argument": namespace_argument, "keys": set(values), "values": values,
                    "files": files, "condition": _keyword(call, "condition"), "line": call.lineno})
    return out


NODES = _launched_nodes()
BY_EXECUTABLE = {n["executable"]: n for n in NODES}


def test_the_launch_file_starts_the_three_nodes_the_visualizer_and_the_player():
    assert {n["executable"] for n in NODES} == {"plant", "monitor", "recorder", "visualizer", "scenario_player"}
    assert BY_EXECUTABLE["visualizer"]["name"] == "visualizer"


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


def test_every_launch_configuration_is_declared_and_every_argument_used():
    declared = set(_arguments())
    used = {ast.literal_eval(c.args[0]) for c in _calls(TREE, "LaunchConfiguration")}
    assert used and used <= declared, f"undeclared launch arguments {sorted(used - declared)}"
    assert declared <= used, f"launch arguments nobody uses {sorted(declared - used)}"


def test_record_argument_defaults_true_and_starts_the_recorder_only_if_true():
    assert _arguments()["record"] == "true"
    condition = BY_EXECUTABLE["recorder"]["condition"]
    assert isinstance(condition, ast.Call) and _call_name(condition) == "IfCondition"
    assert _configuration(condition.args[0]) == "record"
    conditional = {n["executable"] for n in NODES if n["condition"] is not None}
    assert conditional == {"recorder", "scenario_player"}  # the player: only with a scenario


def test_bag_dir_argument_is_the_recorders_output_dir():
    assert "bag_dir" in _arguments()
    assert _configuration(BY_EXECUTABLE["recorder"]["values"]["output_dir"]) == "bag_dir"


def test_namespace_argument_defaults_to_cdpr_and_puts_every_node_there():
    assert _arguments()["namespace"] == "cdpr"
    assert {n["namespace_argument"] for n in NODES} == {"namespace"}  # via **common, on every Node
    assert all("**common" in ast.unparse(c) for c in _calls(TREE, "Node"))


def test_params_file_argument_defaults_to_the_installed_params_yaml_and_every_node_loads_it():
    assert _arguments()["params_file"] == "os.path.join(share, 'config', 'params.yaml')"
    assert ast.unparse(_resolve(ast.Name(id="share"))) == "get_package_share_directory('cdpr_stability')"
    for node in NODES:
        assert [_configuration(f) for f in node["files"]] == ["params_file"], node["executable"]


@pytest.mark.parametrize("argument", ["controller", "omega0", "time_scale"])
def test_plant_arguments_are_passed_to_the_plant(argument):
    assert argument in _arguments()
    assert _configuration(BY_EXECUTABLE["plant"]["values"][argument]) == argument


def test_colours_follow_the_terminal_and_every_node_logs_as_namespace_dot_node():
    variables = {ast.literal_eval(c.args[0]): ast.unparse(c.args[1]) for c in _calls(TREE, "SetEnvironmentVariable")}
    assert "isatty()" in variables["RCUTILS_COLORIZED_OUTPUT"]
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE" in variables
    # no node renames its logger (rclpy's default in a namespace is <namespace>.<node>, checked in
    # tests/nodes/test_visualizer.py), and none overrides the console format that prints it
    assert "RCUTILS_CONSOLE_OUTPUT_FORMAT" not in variables
    assert not any("__log" in ast.unparse(c) or "ros_arguments" in ast.unparse(c) for c in _calls(TREE, "Node"))


def test_the_declaration_reader_sees_a_known_parameter():
    # guards the reader itself: an AST walk that found nothing would make the checks above vacuous
    assert {"omega0", "controller", "time_scale"} <= _declared("cdpr_stability.nodes.plant")
    assert "safety_margin" in _declared("cdpr_stability.nodes.monitor")

"""Imports point one way, from the top down:

cli (commands, the launcher) -> nodes (rclpy adapters) -> suite (scenarios, verdict tally, run plots)
-> gate -> domain -> continuation / model, with bag (MCAP I/O) under the nodes and rosenv (environment
and params files) under everything that reads them. Nothing below the nodes imports ROS.

A module named in a string (``python -m cdpr_stability.nodes.plant``, ``importlib.import_module``)
is a dependency as much as an import, so such a string counts as one."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "cdpr_stability"
ROS_MODULES = ("rclpy", "rcl_interfaces", "builtin_interfaces", "std_msgs", "std_srvs", "geometry_msgs",
               "diagnostic_msgs", "visualization_msgs", "cdpr_stability_msgs", "ament_index_python")
# layer (a folder, or a module of the package's top level) -> the project layers it may import
ALLOWED = {
    "rosenv": {"rosenv"},
    "model": {"model"},
    "continuation": {"continuation"},
    "domain": {"domain", "model", "continuation"},
    "gate": {"gate", "domain"},   # the plant's guard uses the domain's margin code
    "bag": {"bag", "rosenv"},     # bounded file and YAML reads
    "suite": {"suite", "rosenv", "gate", "domain"},
    "nodes": {"nodes", "suite", "gate", "domain", "model", "bag", "rosenv"},
    "cli": {"cli", "nodes", "suite", "gate", "domain", "model", "continuation", "bag", "rosenv"},
}
ROS_FREE = {"rosenv", "model", "continuation", "domain", "gate", "bag", "suite"}
_MODULE_NAME = re.compile(r"cdpr_stability(\.\w+)+")


def layer_files(layer: str) -> list[Path]:
    module = PACKAGE / f"{layer}.py"
    return [module] if module.is_file() else sorted((PACKAGE / layer).rglob("*.py"))


def imported_modules(path: Path, layer_package: str | None = None) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    if layer_package is None:
        layer_package = ".".join(("cdpr_stability",) + path.relative_to(PACKAGE).parts[:-1])
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative import: resolve against the module's package
                base = layer_package.split(".")[: len(layer_package.split(".")) - node.level + 1]
                names.add(".".join(base + ([node.module] if node.module else [])))
            else:
                names.add(node.module)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and _MODULE_NAME.fullmatch(node.value):
            names.add(node.value)
    return names


def test_every_layer_has_rules():
    found = {p.stem if p.is_file() else p.name for p in PACKAGE.iterdir()
             if (p.is_dir() and (p / "__init__.py").is_file()) or (p.suffix == ".py" and p.stem != "__init__")}
    assert found == set(ALLOWED), (f"layers without rules: {found - set(ALLOWED)}, "
                                   f"rules without a layer: {set(ALLOWED) - found}")


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports(layer):
    offenders = []
    for path in layer_files(layer):
        for name in imported_modules(path):
            top = name.split(".")[0]
            if top in ROS_MODULES:
                if layer in ROS_FREE:
                    offenders.append(f"{path.relative_to(PACKAGE)} imports {name} (no ROS below the nodes)")
            elif top == "cdpr_stability" and name != "cdpr_stability":
                target = name.split(".")[1]
                if target not in ALLOWED[layer]:
                    offenders.append(f"{path.relative_to(PACKAGE)} imports {name}")
    assert not offenders, offenders


def test_a_module_named_in_a_string_is_a_dependency(tmp_path):
    """The launcher's ``python -m`` module names are seen: placed in ``suite/`` again, it would fail."""
    probe = tmp_path / "probe.py"
    probe.write_text('"""cdpr_stability.nodes.plant in prose is no dependency."""\n'
                     'COMMAND = ["python", "-m", "cdpr_stability.nodes.plant"]\n')
    assert imported_modules(probe, "cdpr_stability.suite") == {"cdpr_stability.nodes.plant"}
    assert "nodes" not in ALLOWED["suite"]


def test_the_readme_layer_table_lists_the_layers():
    """The README's layer table names every layer of ALLOWED, bottom up in an order the rules respect."""
    readme = (PACKAGE.parent / "README.md").read_text()
    rows = re.findall(r"^\| [^|]+ \| `cdpr_stability/(\w+)(?:\.py|/)` \|", readme, flags=re.M)
    assert sorted(rows) == sorted(ALLOWED)
    for position, layer in enumerate(rows):
        assert ALLOWED[layer] <= set(rows[: position + 1]), f"{layer} imports a layer listed after it"


def test_the_package_docstring_lists_the_layers():
    import cdpr_stability

    listed = re.findall(r"^- ``(\w+)``", cdpr_stability.__doc__, flags=re.M)
    assert listed == re.findall(r"^\| [^|]+ \| `cdpr_stability/(\w+)(?:\.py|/)` \|",
                                (PACKAGE.parent / "README.md").read_text(), flags=re.M)

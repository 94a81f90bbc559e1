"""Imports point one way: model -> continuation (knows no robot) -> domain -> gate -> nodes; bag and suite stay ROS-free."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "cdpr_stability"
ROS_MODULES = ("rclpy", "rcl_interfaces", "builtin_interfaces", "std_msgs", "std_srvs", "geometry_msgs",
               "diagnostic_msgs", "cdpr_stability_msgs", "ament_index_python")
# layer -> the project layers it may import
ALLOWED = {
    "model": {"model"},
    "continuation": {"continuation"},
    "domain": {"domain", "model", "continuation"},
    "gate": {"gate", "domain"},   # the plant's guard uses the domain's margin code
    "bag": {"bag", "rosenv"},     # bounded file and YAML reads (rosenv imports nothing of ROS)
    "suite": {"suite", "rosenv", "gate"},  # the launcher sits above the nodes; it only must not need rclpy
}


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    layer_package = "cdpr_stability." + ".".join(path.relative_to(PACKAGE).parts[:-1])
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
    return names


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports(layer):
    offenders = []
    for path in (PACKAGE / layer).rglob("*.py"):
        for name in imported_modules(path):
            top = name.split(".")[0]
            if top in ROS_MODULES:
                offenders.append(f"{path.relative_to(PACKAGE)} imports {name} (no ROS below the nodes)")
            elif top == "cdpr_stability" and name != "cdpr_stability":
                target = name.split(".")[1]
                if target not in ALLOWED[layer]:
                    offenders.append(f"{path.relative_to(PACKAGE)} imports {name}")
    assert not offenders, offenders

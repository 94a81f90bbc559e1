"""The installed layout is what `ros2 run` needs (ament index, lib/<pkg>/<exe>, share/<pkg>)."""

from __future__ import annotations

import ast
import os
import subprocess
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory

ROOT = Path(__file__).resolve().parents[2]


def declared_executables() -> dict[str, str]:
    """The EXECUTABLES table of setup.py, read without running setup()."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and node.targets[0].id == "EXECUTABLES":
            return ast.literal_eval(node.value)
    raise AssertionError("setup.py has no EXECUTABLES table")


EXECUTABLES = declared_executables()


def test_package_is_in_the_ament_index():
    prefix = Path(get_package_prefix("cdpr_stability"))
    assert (prefix / "share/ament_index/resource_index/packages/cdpr_stability").is_file()
    share = Path(get_package_share_directory("cdpr_stability"))
    assert (share / "package.xml").is_file()
    assert "<name>cdpr_stability</name>" in (share / "package.xml").read_text()
    assert Path(get_package_prefix("cdpr_stability_msgs")) == prefix


def test_wrappers_match_the_executable_table():
    wrappers = {p.name: p.read_text() for p in (ROOT / "resource/ros2run").iterdir()}
    assert set(wrappers) == set(EXECUTABLES)
    for name, module in EXECUTABLES.items():
        assert f"-m {module} " in wrappers[name], name


@pytest.mark.parametrize("name", sorted(EXECUTABLES))
def test_executable_is_installed_and_starts(name, ros_env):
    executable = Path(get_package_prefix("cdpr_stability")) / "lib/cdpr_stability" / name
    assert executable.is_file(), executable
    assert os.access(executable, os.X_OK), executable
    result = subprocess.run([str(executable), "--help"], env=ros_env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip(), "--help printed nothing"


def test_the_version_has_one_home():
    """package.xml holds the version; the package, the installed distribution and the installed manifest
    report it, and no other file of the package spells it."""
    import re
    from importlib.metadata import version

    import cdpr_stability

    manifest = re.search(r"<version>(.*?)</version>", (ROOT / "package.xml").read_text()).group(1)
    installed = re.search(r"<version>(.*?)</version>",
                          (Path(get_package_share_directory("cdpr_stability")) / "package.xml").read_text()).group(1)
    assert cdpr_stability.__version__ == manifest == version("cdpr_stability") == installed
    spelled = [str(p.relative_to(ROOT)) for p in [ROOT / "setup.py", *(ROOT / "cdpr_stability").rglob("*.py")]
               if f'"{manifest}"' in p.read_text() or f"'{manifest}'" in p.read_text()]
    assert not spelled, spelled

"""The domain package loads its submodules on first use: the light users of ``domain.kinds`` (the gate,
the scenario player, the visualizer) do not pay for scipy and the continuation engine."""

from __future__ import annotations

import subprocess
import sys

import cdpr_stability.domain as domain
from cdpr_stability.rosenv import child_environment


def test_importing_the_kinds_loads_neither_scipy_nor_the_engine():
    code = ("import sys, cdpr_stability.domain.kinds, cdpr_stability.suite.summary; "
            "print(sorted(m for m in ('scipy', 'cdpr_stability.continuation', 'cdpr_stability.domain.artifact') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], env=child_environment(0), capture_output=True, text=True,
                         timeout=60, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_every_exported_name_resolves_to_its_module():
    assert set(domain.__all__) == set(domain._MODULE_OF)
    for name in domain.__all__:
        value = getattr(domain, name)
        assert getattr(value, "__module__", f"cdpr_stability.domain.{domain._MODULE_OF[name]}").startswith(
            "cdpr_stability.domain"), name
    assert sorted(dir(domain)) == dir(domain) and set(domain.__all__) <= set(dir(domain))

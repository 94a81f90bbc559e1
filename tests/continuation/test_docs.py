"""The worked example in the package docstring runs and gives the analytic Brusselator answers."""

import numpy as np

import cdpr_stability.continuation as cont


def test_package_docstring_example(capsys):
    code = cont.__doc__.split("::", 1)[1]
    code = "\n".join(line[4:] for line in code.splitlines())
    ns: dict = {}
    exec(compile(code, "<docstring>", "exec"), ns)
    hopf, hc = ns["hopf"], ns["hc"]
    assert abs(hopf.p[1] - 5.0) < 1e-8 and hopf.data["l1"] < 0
    assert np.allclose(hc.param("b"), 1 + hc.param("a") ** 2, atol=1e-9)


def test_public_api_exports():
    for name in ("ContinuationProblem", "ContinuationSettings", "continue_equilibrium", "equilibrium_run",
                 "switch_branch", "continue_fold_curve", "continue_hopf_curve", "Branch", "SpecialPoint",
                 "PointKind", "TerminationReason", "NoConvergenceError", "StepSizeTooSmallError"):
        assert name in cont.__all__ and hasattr(cont, name)

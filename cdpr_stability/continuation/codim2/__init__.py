r"""Two-parameter continuation of fold (LP) and Hopf (H) curves by minimally augmented systems
(Govaerts, *Numerical Methods for Bifurcations of Dynamical Equilibria*, SIAM 2000; MatCont's
``limitpoint`` and ``hopf`` curves).  One module per piece:

* :mod:`.base`: the augmented system ``F(z) = (f(x, a), g(z))`` common to both curves, its
  analytic Jacobian rows and the Newton-chord corrector rows;
* :mod:`.fold`: the fold curve, ``g`` from ``[f_x b; c^T 0] [v; g] = [0; 1]`` (``g = 0`` iff ``f_x``
  is singular), tests CP, BT, ZH, BP; :func:`~.fold.continue_fold_curve`;
* :mod:`.hopf`: the Hopf curve in ``(x, a, kappa = omega^2)``, ``G`` from
  ``[f_x^2 + kappa I  B; C^T 0] [V; G] = [0; I_2]``, tests BT, ZH, HH, GH;
  :func:`~.hopf.continue_hopf_curve` (also BT -> Hopf switching);
* :mod:`.spectrum` (ZH / HH test functions over a spectrum), :mod:`.hopf_vectors` (2x2 algebra of
  the Hopf bases), :mod:`.drivers` (start correction and the run(s) of the tracer).

Both drivers continue one direction by default (as MatCont does; ``settings.backward`` picks which);
``both_directions=True`` runs the other one too and merges them (the backward run is skipped when the
forward one closed the curve).  Closed curves are detected by the engine.
"""

from .fold import FoldCurveSystem, continue_fold_curve
from .hopf import HopfCurveSystem, continue_hopf_curve

__all__ = ["FoldCurveSystem", "HopfCurveSystem", "continue_fold_curve", "continue_hopf_curve"]

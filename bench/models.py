"""Python f(x, p) of the bench models (the same equations as bench/auto/*.f90).

Parameter vectors use AUTO's PAR order, so p[i] is PAR(i+1):
  brusselator  p = (b, a)                x = (x, y)
  lorenz       p = (r, sigma, beta)      x = (x, y, z)
  cdpr         p = cdpr_stability.model.PARAM_NAMES = (x_r, y_r, omega0, m, inertia, radius, b, xi, c_moy)
               (the project's model, cdpr_stability.model.vector_field(kind)); bench/auto/cdpr.f90
               has PAR(1..9) in the same order.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


class Model:
    """f, its Jacobians and, optionally, ``fjac(x, p[, free=]) -> (f, f_x, f_p)`` in one call (AUTO's
    FUNC with IJAC = 1; passed to the engine as ``f_and_jacobians``), and the vectorised forms over
    the rows of ``X (m, n)``: ``f_many(X, p) -> (m, n)``, ``fjac_many(X, p) -> ((m, n), (m, n, n),
    (m, n, n_params))`` (the engine's ``f_many`` / ``f_and_jacobians_many``: one call for all
    collocation points of a limit cycle)."""

    def __init__(self, name, f, jac_x, jac_p, x0, p0, param_names, fjac=None, f_many=None, fjac_many=None):
        self.name, self.f, self.jac_x, self.jac_p, self.fjac = name, f, jac_x, jac_p, fjac
        # vectorised forms over rows of states (the engine's f_many / f_and_jacobians_many)
        self.f_many, self.fjac_many = f_many, fjac_many
        self.x0 = np.asarray(x0, dtype=float)
        self.p0 = np.asarray(p0, dtype=float)
        self.param_names = tuple(param_names)


# ----------------------------------------------------------------------------- Brusselator
def bru_f(x, p):
    b, a = p[0], p[1]
    return np.array([a - (b + 1.0) * x[0] + x[0] ** 2 * x[1], b * x[0] - x[0] ** 2 * x[1]])


def bru_jac_x(x, p):
    b = p[0]
    return np.array([[-(b + 1.0) + 2 * x[0] * x[1], x[0] ** 2], [b - 2 * x[0] * x[1], -x[0] ** 2]])


def bru_jac_p(x, p):
    return np.array([[-x[0], 1.0], [x[0], 0.0]])


def bru_fjac(x, p):
    """(f, f_x, f_p) in one pass, sharing x^2 y and x y (the formulas of bru_f / bru_jac_x / bru_jac_p)."""
    x0, x1 = float(x[0]), float(x[1])
    b, a = float(p[0]), float(p[1])
    xx, xy = x0 * x0, x0 * x1
    xxy = xx * x1
    return (np.array([a - (b + 1.0) * x0 + xxy, b * x0 - xxy]),
            np.array([[-(b + 1.0) + 2 * xy, xx], [b - 2 * xy, -xx]]),
            np.array([[-x0, 1.0], [x0, 0.0]]))


def bru_f_many(X, p):
    """bru_f at every row of X (m, 2): the same formulas on the columns."""
    b, a = float(p[0]), float(p[1])
    x0, x1 = X[:, 0], X[:, 1]
    xxy = x0 * x0 * x1
    F = np.empty(X.shape)
    F[:, 0] = a - (b + 1.0) * x0 + xxy
    F[:, 1] = b * x0 - xxy
    return F


def bru_fjac_many(X, p):
    """bru_fjac at every row of X (m, 2): F (m, 2), f_x (m, 2, 2), f_p (m, 2, 2)."""
    b, a = float(p[0]), float(p[1])
    x0, x1 = X[:, 0], X[:, 1]
    xx, xy = x0 * x0, x0 * x1
    xxy = xx * x1
    m = X.shape[0]
    F = np.empty((m, 2))
    F[:, 0] = a - (b + 1.0) * x0 + xxy
    F[:, 1] = b * x0 - xxy
    A = np.empty((m, 2, 2))
    A[:, 0, 0] = -(b + 1.0) + 2 * xy
    A[:, 0, 1] = xx
    A[:, 1, 0] = b - 2 * xy
    A[:, 1, 1] = -xx
    P = np.zeros((m, 2, 2))
    P[:, 0, 0] = -x0
    P[:, 0, 1] = 1.0
    P[:, 1, 0] = x0
    return F, A, P


def brusselator() -> Model:
    a, b = 1.0, 0.5
    return Model("brusselator", bru_f, bru_jac_x, bru_jac_p, [a, b / a], [b, a], ("b", "a"), fjac=bru_fjac,
                 f_many=bru_f_many, fjac_many=bru_fjac_many)


# ----------------------------------------------------------------------------- Lorenz
def lor_f(x, p):
    r, s, be = p[0], p[1], p[2]
    return np.array([s * (x[1] - x[0]), r * x[0] - x[1] - x[0] * x[2], x[0] * x[1] - be * x[2]])


def lor_jac_x(x, p):
    r, s, be = p[0], p[1], p[2]
    return np.array([[-s, s, 0.0], [r - x[2], -1.0, -x[0]], [x[1], x[0], -be]])


def lor_jac_p(x, p):
    return np.array([[0.0, x[1] - x[0], 0.0], [x[0], 0.0, 0.0], [0.0, 0.0, -x[2]]])


def lor_fjac(x, p):
    """(f, f_x, f_p) in one pass (the formulas of lor_f / lor_jac_x / lor_jac_p)."""
    x0, x1, x2 = float(x[0]), float(x[1]), float(x[2])
    r, s, be = float(p[0]), float(p[1]), float(p[2])
    return (np.array([s * (x1 - x0), r * x0 - x1 - x0 * x2, x0 * x1 - be * x2]),
            np.array([[-s, s, 0.0], [r - x2, -1.0, -x0], [x1, x0, -be]]),
            np.array([[0.0, x1 - x0, 0.0], [x0, 0.0, 0.0], [0.0, 0.0, -x2]]))


def lorenz() -> Model:
    return Model("lorenz", lor_f, lor_jac_x, lor_jac_p, [0.0, 0.0, 0.0], [0.0, 10.0, 8.0 / 3.0],
                 ("r", "sigma", "beta"), fjac=lor_fjac)


# ----------------------------------------------------------------------------- CDPR
STUDY_OMEGA0 = {"pid": 0.5, "pd": 0.8}
# Table I (MODEL.md); the order of cdpr_stability.model.PARAM_NAMES[3:] and of PAR(4..9) in cdpr.f90
TABLE_I = {"m": 1.0, "inertia": 50e-6, "radius": 0.05, "b": 0.7, "xi": 0.7, "c_moy": 0.05}


def cdpr(kind: str) -> Model:
    """The project's closed loop (cdpr_stability.model); raises ImportError while it is missing."""
    from cdpr_stability.model import vector_field

    vf = vector_field(kind)
    names = tuple(vf.param_names)
    values = {"x_r": 0.0, "y_r": 0.0, "omega0": STUDY_OMEGA0[kind], **TABLE_I}
    p0 = [values[n] for n in names]
    return Model(f"cdpr_{kind}", vf.f, vf.jac_x, vf.jac_p, np.zeros(vf.n_states), p0, names, fjac=vf.f_and_jacobians)


def cdpr_auto_par(kind: str) -> list[float]:
    """PAR(1..9) of bench/auto/cdpr.f90 at the study point (q_r = 0)."""
    return [0.0, 0.0, STUDY_OMEGA0[kind], *TABLE_I.values()]

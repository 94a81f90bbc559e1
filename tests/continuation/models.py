"""Small analytic test systems (shared by the continuation tests)."""

import numpy as np


def fold_nf(u, p):                     # x' = mu - x^2
    return np.array([p[0] - u[0] ** 2])


def hopf_nf(s, omega=1.0):
    """Cartesian form of r' = mu r + s r^3, theta' = omega."""
    def f(u, p):
        x, y = u
        r2 = x * x + y * y
        return np.array([p[0] * x - omega * y + s * x * r2, omega * x + p[0] * y + s * y * r2])
    return f


def pitchfork(u, p):                   # x' = mu x - x^3, y' = -y
    return np.array([p[0] * u[0] - u[0] ** 3, -u[1]])


def brusselator(u, p):
    x, y = u
    a, b = p
    return np.array([a - (b + 1) * x + x * x * y, b * x - x * x * y])


def brusselator_jac_x(u, p):
    x, y = u
    _a, b = p
    return np.array([[-(b + 1) + 2 * x * y, x * x], [b - 2 * x * y, -x * x]])


def brusselator_jac_p(u, p):
    x, _y = u
    return np.array([[1.0, -x], [0.0, x]])


def lorenz(u, p):
    x, y, z = u
    s, r, b = p
    return np.array([s * (y - x), r * x - y - x * z, x * y - b * z])


def cusp(u, p):                        # x' = b1 + b2 x - x^3
    return np.array([p[0] + p[1] * u[0] - u[0] ** 3])


def bt_nf(s):                          # x' = y, y' = b1 + b2 x + x^2 + s x y
    def f(u, p):
        x, y = u
        return np.array([y, p[0] + p[1] * x + x * x + s * x * y])
    return f


def bautin3(u, p):
    """Bautin normal form (GH at (b1, b2) = (0, 0)) with a stable third variable."""
    x, y, w = u
    b1, b2 = p
    r2 = x * x + y * y
    return np.array([b1 * x - y + b2 * x * r2 - x * r2 * r2 + 0.3 * w * x,
                     x + b1 * y + b2 * y * r2 - y * r2 * r2 + 0.1 * w * w,
                     -2.0 * w + x * x])


def bautin3_jac(u, p):
    x, y, w = u
    b1, b2 = p
    r2 = x * x + y * y
    return np.array([
        [b1 + b2 * r2 + 2 * b2 * x * x - r2 * r2 - 4 * x * x * r2 + 0.3 * w, -1 + 2 * b2 * x * y - 4 * x * y * r2, 0.3 * x],
        [1 + 2 * b2 * x * y - 4 * x * y * r2, b1 + b2 * r2 + 2 * b2 * y * y - r2 * r2 - 4 * y * y * r2, 0.2 * w],
        [2 * x, 0.0, -2.0]])


# ----------------------------------------------------------- vectorised forms (rows of states)
def rows(f):
    """The vectorised form ``F(X, p)[k] = f(X[k], p)`` of an ``f`` written elementwise in the state's
    components (``x, y = u`` and arithmetic on them): ``f`` applied to the columns ``X.T``."""
    def f_many(X, p):
        return np.asarray(f(X.T, p)).T
    return f_many


def brusselator_fjac_many(X, p):
    """Brusselator ``(F, f_x, f_p)`` at every row of ``X`` (m, 2), parameters ``(a, b)``, written on the
    columns (the formulas of brusselator_jac_x / brusselator_jac_p)."""
    x, y = X[:, 0], X[:, 1]
    _a, b = p
    m = X.shape[0]
    A = np.empty((m, 2, 2))
    A[:, 0, 0] = -(b + 1) + 2 * x * y
    A[:, 0, 1] = x * x
    A[:, 1, 0] = b - 2 * x * y
    A[:, 1, 1] = -x * x
    P = np.zeros((m, 2, 2))
    P[:, 0, 0] = 1.0
    P[:, 0, 1] = -x
    P[:, 1, 1] = x
    return rows(brusselator)(X, p), A, P

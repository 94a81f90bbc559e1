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

"""Problem definition: ``dx/dt = f(x, p)`` with derivatives.

Derivatives, best available first:

1. user-supplied ``jac_x(x, p)`` (n x n) and ``jac_p(x, p)`` (n x n_params), or a combined
   ``f_and_jacobians(x, p) -> (f, f_x, f_p)`` (AUTO's FUNC with IJAC = 1: one pass of the model gives
   all three; the continuation inner loop, which needs them at the same point, then calls only it);
2. complex step, ``f_x e_j = Im f(x + i h e_j, p) / h`` with ``h = 1e-20`` (exact to rounding), used
   when f is *complex-safe*.  This is detected once at construction by comparing a complex-step
   directional derivative with a central difference (functions using ``abs``, ``max``, ``np.real``...
   fail this check or raise, and then fall back);
3. central finite differences with ``h = eps^(1/3) max(1, |x_j|)``.

Higher derivatives (the multilinear forms ``B(u, v) = D^2 f[u, v]`` and ``C(u, v, w) = D^3 f[u, v, w]``
needed by the normal forms and branch switching) are central differences of the exact(ish)
directional derivative ``D f(x, p)[u]``.
"""

from __future__ import annotations

import inspect
from typing import Callable, Sequence

import numpy as np

from .errors import ProblemDefinitionError

ArrayFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
#: ``(x, p[, free=indices]) -> (f (n,), f_x (n, n), f_p (n, n_params) or (n, len(indices)))``
FJacFn = Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]]
#: ``(X (m, n), p) -> F (m, n)``: f at every row of X (one parameter vector)
ManyFn = Callable[[np.ndarray, np.ndarray], np.ndarray]

_EPS = np.finfo(float).eps
_FLOAT = np.dtype(float)
_CS_H = 1e-20


def _accepts_free(fn) -> bool:
    """Whether ``fn(x, p, free=indices)`` is supported (a keyword ``free`` or ``**kwargs``)."""
    if fn is None:
        return False
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return False
    for prm in sig.parameters.values():
        if prm.kind is inspect.Parameter.VAR_KEYWORD:
            return True
        if prm.name == "free" and prm.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY):
            return True
    return False


class ContinuationProblem:
    """An autonomous vector field ``f(x, p)`` with a starting point and named parameters.

    Parameters
    ----------
    f : callable ``f(x, p) -> array (n,)``; ``p`` is the full parameter vector.
    x0, p0 : starting state (approximate equilibrium) and full parameter vector.
    param_names : names of the entries of ``p`` (default ``p0, p1, ...``).
    free : name (or names, for codim-2 curves) of the free parameter(s); can be overridden per run.
    jac_x, jac_p : optional analytic Jacobians ``(n, n)`` and ``(n, n_params)``.  If ``jac_p`` accepts a
        keyword ``free`` (``jac_p(x, p, free=indices) -> (n, len(indices))``, detected once), only the
        columns of the free parameters are requested.
    f_and_jacobians : optional ``(x, p) -> (f(x, p), f_x(x, p), f_p(x, p))`` in one call, shapes ``(n,)``,
        ``(n, n)``, ``(n, n_params)``; if it accepts ``free=`` (as ``jac_p``) it gets the parameter
        indices wanted and returns ``f_p[:, indices]``, shape ``(n, len(indices))`` (possibly 0 columns).
        Its f must be the same function as ``f`` (which is still evaluated alone: corrector residuals,
        finite differences).  When given, :meth:`f_and_jacobians`, :meth:`f_and_extended_jacobian` and
        :meth:`jacobians` (the per-point calls of the curve systems) call only it; ``jac_x`` / ``jac_p``
        default to its blocks, so everything else (``jac_dir``, ``B``, ``C``, normal forms) treats the
        derivatives as analytic.  Checked once at ``(x0, p0)``: shapes, finiteness, ``f`` agreeing with
        ``f(x0, p0)``, the blocks agreeing with ``jac_x`` / ``jac_p`` if those are given too, and every
        entry agreeing with a central difference of ``f`` (as separate ``jac_x`` / ``jac_p`` are,
        ``check_jacobians``).  The arrays
        it returns are handed on to the engine, which may keep them: return fresh ones, not a cache.
    f_many : optional vectorised f, ``f_many(X, p) -> F`` with ``F[k] = f(X[k], p)``, shapes ``(m, n)``
        (the rows of ``X`` are states, one ``p`` for all): :meth:`f_many` calls it once for all rows
        instead of looping over ``f`` (the limit cycles' collocation points, ``m = ntst ncol``).
    f_and_jacobians_many : optional vectorised ``f_and_jacobians``, ``(X, p) -> (F, A, P)`` with
        ``F[k] = f(X[k], p)`` ``(m, n)``, ``A[k] = f_x(X[k], p)`` ``(m, n, n)`` and ``P[k] = f_p(X[k], p)``
        ``(m, n, n_params)``; if it accepts ``free=`` (as ``f_and_jacobians``) ``P[k] = f_p(X[k], p)[:, free]``,
        ``(m, n, len(free))``.  :meth:`f_and_jacobians_many` calls it once for all rows; without it (or
        ``f_many``) those methods loop over the scalar forms, with the same results.  Both vectorised
        forms are checked once at construction on three states near ``x0`` against the scalar ``f`` and
        :meth:`f_and_jacobians` (shapes, values: :class:`ProblemDefinitionError` naming the output, row
        and entry); with ``check_jacobians=False`` only the shapes.
    diff : ``'auto'`` (default: analytic > complex step > finite differences), ``'complex'`` or ``'fd'``.
    check_jacobians : (default True) check the supplied derivatives once at ``(x0, p0)``, entry by
        entry, against central differences of ``f`` (:meth:`_check_derivatives`: ``f_x`` and the
        columns of ``f_p`` of ``free`` if set, else all); a wrong entry raises
        :class:`ProblemDefinitionError` naming it (row, column, supplied and estimated values).
        ``False`` skips the check (e.g. a model whose f is not smooth at ``x0``).
    """

    def __init__(self, f: ArrayFn, x0: Sequence[float], p0: Sequence[float], param_names: Sequence[str] | None = None,
                 free: str | Sequence[str] | None = None, jac_x: ArrayFn | None = None,
                 jac_p: ArrayFn | None = None, diff: str = "auto", name: str = "",
                 f_and_jacobians: FJacFn | None = None, check_jacobians: bool = True,
                 f_many: ManyFn | None = None, f_and_jacobians_many: FJacFn | None = None) -> None:
        self.f = f
        self.x0 = np.atleast_1d(np.asarray(x0, dtype=float)).copy()
        self.p0 = np.atleast_1d(np.asarray(p0, dtype=float)).copy()
        self.n = self.x0.size
        self.param_names = tuple(param_names) if param_names is not None else tuple(f"p{i}" for i in range(self.p0.size))
        if len(self.param_names) != self.p0.size:
            raise ProblemDefinitionError(f"{len(self.param_names)} parameter names for {self.p0.size} parameters")
        self.free = free
        self.name = name
        self._fjac = f_and_jacobians
        self._fjac_free = _accepts_free(f_and_jacobians)
        user_jac_x, user_jac_p = jac_x, jac_p
        if f_and_jacobians is not None:
            # the blocks of the combined callback stand in for missing separate Jacobians
            jac_x = self._fjac_x if jac_x is None else jac_x
            jac_p = self._fjac_p if jac_p is None else jac_p
        self._jac_x, self._jac_p = jac_x, jac_p
        self._jac_p_free = _accepts_free(jac_p)
        self.n_evals = 0
        f0 = self.rhs(self.x0, self.p0)
        if f0.shape != (self.n,):
            raise ProblemDefinitionError(f"f(x0, p0) has shape {f0.shape}, expected ({self.n},)")
        if not np.all(np.isfinite(f0)):
            raise ProblemDefinitionError(f"f(x0, p0) is not finite: {f0}")
        if check_jacobians and f_and_jacobians is not None:
            self._check_fjac(f0, user_jac_x, user_jac_p)
        elif check_jacobians and (jac_x is not None or jac_p is not None):
            self._check_user_jacobians()
        if diff not in ("auto", "complex", "fd"):
            raise ProblemDefinitionError(f"diff must be 'auto', 'complex' or 'fd', not {diff!r}")
        # with both Jacobians supplied nothing is differentiated by complex step: skip the check
        # (it would evaluate f at complex arguments the user's f may not accept)
        need_cs = diff == "complex" or (diff == "auto" and (jac_x is None or jac_p is None))
        self.complex_safe = self._check_complex_safe() if need_cs else False
        if diff == "complex" and not self.complex_safe:
            raise ProblemDefinitionError("diff='complex' requested but f is not complex-step safe")
        self._f_many = f_many
        self._fjac_many = f_and_jacobians_many
        self._fjac_many_free = _accepts_free(f_and_jacobians_many)
        if f_many is not None or f_and_jacobians_many is not None:
            self._check_many(check_jacobians)

    # ------------------------------------------------------------------ basics
    def index(self, name: str) -> int:
        """Index of parameter ``name`` in ``p``."""
        try:
            return self.param_names.index(name)
        except ValueError:
            raise ProblemDefinitionError(f"unknown parameter {name!r}; known: {self.param_names}") from None

    def free_indices(self, free: str | Sequence[str] | None, count: int) -> list[int]:
        """Indices of the free parameter(s), checking that ``count`` of them are given."""
        free = self.free if free is None else free
        if free is None:
            if len(self.param_names) == count:
                free = self.param_names
            else:
                raise ProblemDefinitionError(f"choose {count} free parameter(s) among {self.param_names}")
        names = [free] if isinstance(free, str) else list(free)
        if len(names) < count:
            raise ProblemDefinitionError(f"need {count} free parameters, got {names}")
        return [self.index(nm) for nm in names[:count]]

    def rhs(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``f(x, p)`` as a float array."""
        self.n_evals += 1
        r = self.f(x, p)
        if type(r) is np.ndarray and r.dtype is _FLOAT and r.ndim == 1:
            return r        # already what the conversion would return (the same object)
        return np.asarray(r, dtype=float).reshape(-1)

    def _rhs_c(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        self.n_evals += 1
        return np.asarray(self.f(x, p), dtype=complex).reshape(-1)

    def _check_complex_safe(self) -> bool:
        rng = np.random.default_rng(12345)
        ux = rng.standard_normal(self.n)
        up = rng.standard_normal(self.p0.size)
        x, p = self.x0, self.p0
        try:
            with np.errstate(all="ignore"):
                fc = self._rhs_c(x + 1j * _CS_H * ux, p + 1j * _CS_H * up)
        except Exception:
            return False
        if not np.all(np.isfinite(fc)):
            return False
        d_cs = fc.imag / _CS_H
        h = 1e-6 * max(1.0, float(np.linalg.norm(x)), float(np.linalg.norm(p)))
        d_fd = (self.rhs(x + h * ux, p + h * up) - self.rhs(x - h * ux, p - h * up)) / (2 * h)
        scale = 1.0 + np.abs(d_fd) + np.abs(d_cs)
        return bool(np.all(np.abs(d_cs - d_fd) <= 1e-5 * scale))

    # -------------------------------------------------------------- Jacobians
    def jac_x(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``f_x(x, p)``, shape (n, n)."""
        if self._jac_x is not None:
            return np.asarray(self._jac_x(x, p), dtype=float).reshape(self.n, self.n)
        return self.f_and_jacobians(x, p, ())[1]

    def jac_p(self, x: np.ndarray, p: np.ndarray, idx: Sequence[int] | None = None) -> np.ndarray:
        """``f_p(x, p)`` restricted to the parameter indices ``idx`` (default all), shape (n, len(idx))."""
        idx = list(range(p.size)) if idx is None else list(idx)
        if self._jac_p is not None:
            return self._user_jac_p(x, p, idx)
        if self._jac_x is not None:
            return self._fd_p(np.asarray(x, dtype=float), np.asarray(p, dtype=float), idx)
        return self.f_and_jacobians(x, p, idx)[2]

    def f_and_jacobians(self, x: np.ndarray, p: np.ndarray, idx: Sequence[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f, f_x, f_p[:, idx])`` at one point, computing f only once where possible (one call of
        the user's ``f_and_jacobians`` if given)."""
        if self._fjac is not None:
            return self._call_fjac(x, p, list(idx))
        x = np.asarray(x, dtype=float)
        p = np.asarray(p, dtype=float)
        idx = list(idx)
        n = self.n
        if self._jac_x is not None:
            f0 = self.rhs(x, p)
            A = np.asarray(self._jac_x(x, p), dtype=float).reshape(n, n)
            if idx:
                if self._jac_p is not None:
                    P = self._user_jac_p(x, p, idx)
                else:
                    P = self._fd_p(x, p, idx)
            else:
                P = np.zeros((n, 0))
            return f0, A, P
        if self.complex_safe:
            J = np.empty((n, n + len(idx)))
            xc = x.astype(complex)
            f0 = None
            for j in range(n):   # one complex evaluation per column (f is not assumed vectorised)
                xc[j] += 1j * _CS_H
                fc = self._rhs_c(xc, p)
                xc[j] = x[j]
                J[:, j] = fc.imag / _CS_H
                if f0 is None:
                    f0 = fc.real.copy()
            pc = p.astype(complex)
            for k, i in enumerate(idx):
                pc[i] += 1j * _CS_H
                fc = self._rhs_c(x, pc)
                pc[i] = p[i]
                J[:, n + k] = fc.imag / _CS_H
            if f0 is None:
                f0 = self.rhs(x, p)
            if self._jac_p is not None and idx:
                J[:, n:] = self._user_jac_p(x, p, idx)
            return f0, J[:, :n], J[:, n:]
        f0 = self.rhs(x, p)
        A = np.empty((n, n))
        for j in range(n):
            h = _EPS ** (1 / 3) * max(1.0, abs(x[j]))
            e = np.zeros(n)
            e[j] = h
            A[:, j] = (self.rhs(x + e, p) - self.rhs(x - e, p)) / (2 * h)
        if idx and self._jac_p is not None:
            P = self._user_jac_p(x, p, idx)
        else:
            P = self._fd_p(x, p, idx)
        return f0, A, P

    def f_many(self, X: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``F`` with ``F[k] = f(X[k], p)`` (``X`` of shape ``(m, n)``): one call of the user's ``f_many``,
        else the ``F`` of one ``f_and_jacobians_many`` call, else one ``f`` per row."""
        X = np.asarray(X, dtype=float)
        m = X.shape[0]
        if self._f_many is not None:
            self.n_evals += m
            return self._as_rows(self._f_many(X, p), (m, self.n), "f_many")
        if self._fjac_many is not None:
            return self._call_fjac_many(X, p, [])[0]
        rhs = self.rhs
        F = np.empty((m, self.n))
        for k in range(m):
            F[k] = rhs(X[k], p)
        return F

    def f_and_jacobians_many(self, X: np.ndarray, p: np.ndarray, idx: Sequence[int]
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`f_and_jacobians` at every row of ``X`` (shape ``(m, n)``, one ``p``): ``(F (m, n),
        A (m, n, n), P (m, n, len(idx)))``, e.g. at the collocation points of a limit cycle.  One call
        of the user's ``f_and_jacobians_many`` if given; else, with the user's ``f_and_jacobians``, a
        loop calling it directly and writing its answers into the result arrays (the per-call checks
        and conversions of :meth:`_call_fjac` are the arrays' own assignments here); otherwise one
        :meth:`f_and_jacobians` per row."""
        X = np.asarray(X, dtype=float)
        idx = [int(i) for i in idx]
        if self._fjac_many is not None:
            return self._call_fjac_many(X, p, idx)
        m, n = X.shape[0], self.n
        F = np.empty((m, n))
        A = np.empty((m, n, n))
        P = np.empty((m, n, len(idx)))
        fj = self._fjac
        if fj is None:
            for k in range(m):
                F[k], A[k], P[k] = self.f_and_jacobians(X[k], p, idx)
            return F, A, P
        self.n_evals += m
        if self._fjac_free:
            for k in range(m):
                F[k], A[k], P[k] = fj(X[k], p, free=idx)
        else:
            one = idx[0] if len(idx) == 1 else None
            for k in range(m):
                f, a, pk = fj(X[k], p)
                F[k] = f
                A[k] = a
                if one is not None and type(pk) is np.ndarray and pk.ndim == 2:
                    P[k, :, 0] = pk[:, one]         # (basic indexing: a third of the fancy index's cost)
                else:
                    P[k] = np.asarray(pk, dtype=float).reshape(n, -1)[:, idx]
        return F, A, P

    @staticmethod
    def _as_rows(a, shape: tuple[int, ...], name: str) -> np.ndarray:
        """``a`` as a float array of ``shape`` (passed on when it already is one), else a
        :class:`ProblemDefinitionError` naming the vectorised callback."""
        if type(a) is np.ndarray and a.dtype is _FLOAT and a.shape == shape:
            return a
        a = np.asarray(a, dtype=float)
        if a.shape != shape:
            raise ProblemDefinitionError(f"{name} returned shape {a.shape}, expected {shape}")
        return a

    def _call_fjac_many(self, X: np.ndarray, p: np.ndarray, idx: list[int]
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(F, A, P[:, :, idx])`` from one call of the user's ``f_and_jacobians_many``."""
        m, n = X.shape[0], self.n
        self.n_evals += m
        name = "f_and_jacobians_many"
        if self._fjac_many_free:
            F, A, P = self._fjac_many(X, p, free=idx)
            P = self._as_rows(P, (m, n, len(idx)), name + ": P")
        else:
            F, A, P = self._fjac_many(X, p)
            P = self._as_rows(P, (m, n, p.size), name + ": P")[:, :, idx]
        return self._as_rows(F, (m, n), name + ": F"), self._as_rows(A, (m, n, n), name + ": A"), P

    def _check_many(self, check_values: bool) -> None:
        """Construction-time check of ``f_many`` / ``f_and_jacobians_many`` on the rows ``x0`` and ``x0 +
        1e-3 (1 + |x0|) r_k`` (``r_k`` fixed pseudo-random, so that rows are told apart): shapes, and
        (``check_values``) every entry against the scalar ``f`` / :meth:`f_and_jacobians` at that row,
        within ``1e-8`` of the row's magnitude (two codings of the same function round differently)."""
        rng = np.random.default_rng(2718)
        x0 = self.x0
        X = np.vstack([x0, x0 + 1e-3 * (1.0 + np.abs(x0)) * rng.standard_normal((2, self.n))])
        p = self.p0
        idx = self._checked_columns()
        got, want = [], []
        if self._f_many is not None:
            F = self._as_rows(self._f_many(X.copy(), p.copy()), X.shape, "f_many")
            got.append(("f_many: F", F))
            if check_values:
                want.append(np.array([self.rhs(x, p) for x in X]))
        if self._fjac_many is not None:
            F, A, P = self._call_fjac_many(X.copy(), p.copy(), idx)
            got += [("f_and_jacobians_many: F", F), ("f_and_jacobians_many: A", A), ("f_and_jacobians_many: P", P)]
            if check_values:
                rows = [self.f_and_jacobians(x, p, idx) for x in X]
                want += [np.array([r[i] for r in rows]) for i in range(3)]
        for (name, a), ref in zip(got, want):
            if not np.all(np.isfinite(a)):
                raise ProblemDefinitionError(f"{name} is not finite at x0")
            scale = 1.0 + np.max(np.abs(ref).reshape(ref.shape[0], -1), axis=1)
            err = np.abs(a - ref).reshape(ref.shape[0], -1) / scale[:, None]
            k, e = np.unravel_index(int(np.argmax(err)), err.shape)
            if err[k, e] > 1e-8:
                entry = tuple(int(i) for i in np.unravel_index(int(e), ref.shape[1:]))
                raise ProblemDefinitionError(
                    f"{name}[{k}][{', '.join(map(str, entry))}] = {a[k][entry]:.10g}, but the scalar form gives "
                    f"{ref[k][entry]:.10g} at row {k} (x = {X[k].tolist()})")

    def f_and_extended_jacobian(self, x: np.ndarray, p: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(f, [f_x  f_p[:, i]])`` (shape (n,) and (n, n+1)) at one point: the residual and Jacobian of
        an equilibrium curve in parameter ``i``.  With analytic ``jac_x`` the blocks are written straight
        into the (n, n+1) result (the continuation inner loop calls this once or twice per point); with
        ``f_and_jacobians`` all three come from one call of it."""
        if self._fjac is not None:
            return self._fjac_extended(x, p, i)
        if self._jac_x is None:
            f0, A, P = self.f_and_jacobians(x, p, (i,))
            return f0, np.hstack([A, P])
        n = self.n
        f0 = self.rhs(x, p)
        J = np.empty((n, n + 1))
        A = self._jac_x(x, p)
        if type(A) is np.ndarray and A.shape == (n, n):
            J[:, :n] = A
        else:
            J[:, :n] = np.asarray(A, dtype=float).reshape(n, n)
        if self._jac_p is None:
            J[:, n:] = self._fd_p(np.asarray(x, dtype=float), np.asarray(p, dtype=float), (i,))
            return f0, J
        free = self._jac_p_free
        P = self._jac_p(x, p, free=[i]) if free else self._jac_p(x, p)
        if type(P) is np.ndarray and P.ndim == 2 and P.shape[0] == n and (P.shape[1] == 1 or not free):
            J[:, n] = P[:, 0 if free else i]
        elif free:              # (a wrongly shaped answer fails here, as in f_and_jacobians)
            J[:, n:] = np.asarray(P, dtype=float).reshape(n, 1)
        else:
            J[:, n] = np.asarray(P, dtype=float).reshape(n, -1)[:, i]
        return f0, J

    # --------------------------------------------- the combined user callback
    def _call_fjac(self, x: np.ndarray, p: np.ndarray, idx: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f, f_x, f_p[:, idx])`` from one call of the user's ``f_and_jacobians`` as float arrays of
        the documented shapes (answers that already are such arrays are passed on, not copied)."""
        n = self.n
        self.n_evals += 1
        if self._fjac_free:
            f, A, P = self._fjac(x, p, free=idx)
            if not (type(P) is np.ndarray and P.dtype is _FLOAT and P.shape == (n, len(idx))):
                P = np.asarray(P, dtype=float).reshape(n, len(idx))
        else:
            f, A, P = self._fjac(x, p)
            P = np.asarray(P, dtype=float).reshape(n, -1)[:, idx]
        if not (type(f) is np.ndarray and f.dtype is _FLOAT and f.ndim == 1):
            f = np.asarray(f, dtype=float).reshape(n)
        if not (type(A) is np.ndarray and A.dtype is _FLOAT and A.shape == (n, n)):
            A = np.asarray(A, dtype=float).reshape(n, n)
        return f, A, P

    def _fjac_extended(self, x: np.ndarray, p: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`f_and_extended_jacobian` from one call of the user's ``f_and_jacobians``."""
        n = self.n
        self.n_evals += 1
        if self._fjac_free:
            f, A, P = self._fjac(x, p, free=[i])
            if (type(A) is np.ndarray and type(P) is np.ndarray and A.dtype is _FLOAT and P.dtype is _FLOAT
                    and A.shape == (n, n) and P.shape == (n, 1)):
                J = np.concatenate((A, P), axis=1)          # the common case: one copy of each block
            else:               # a wrongly shaped answer fails here, as in _call_fjac
                J = np.empty((n, n + 1))
                J[:, :n] = np.asarray(A, dtype=float).reshape(n, n)
                J[:, n:] = np.asarray(P, dtype=float).reshape(n, 1)
        else:
            f, A, P = self._fjac(x, p)
            J = np.empty((n, n + 1))
            if type(A) is np.ndarray and type(P) is np.ndarray and A.shape == (n, n) and P.ndim == 2 and P.shape[0] == n:
                J[:, :n] = A            # (float arrays of the documented shapes: no conversions)
                J[:, n] = P[:, i]
            else:
                J[:, :n] = np.asarray(A, dtype=float).reshape(n, n)
                J[:, n] = np.asarray(P, dtype=float).reshape(n, -1)[:, i]
        if not (type(f) is np.ndarray and f.dtype is _FLOAT and f.ndim == 1):
            f = np.asarray(f, dtype=float).reshape(n)
        return f, J

    def _fjac_x(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``jac_x`` when only ``f_and_jacobians`` is given: its ``f_x`` (no parameter column asked)."""
        return self._call_fjac(x, p, [])[1]

    def _fjac_p(self, x: np.ndarray, p: np.ndarray, free: Sequence[int] | None = None) -> np.ndarray:
        """``jac_p`` when only ``f_and_jacobians`` is given: its ``f_p`` (columns ``free``, default all)."""
        return self._call_fjac(x, p, list(range(self.p0.size)) if free is None else [int(j) for j in free])[2]

    def _check_fjac(self, f0: np.ndarray, jac_x: ArrayFn | None, jac_p: ArrayFn | None) -> None:
        """Construction-time checks of ``f_and_jacobians`` at ``(x0, p0)`` (see the class docstring);
        raises :class:`ProblemDefinitionError`.  Columns checked: those of ``free`` if set, else all."""
        x, p, n = self.x0, self.p0, self.n
        idx = self._checked_columns()
        out = self._fjac(x.copy(), p.copy(), free=list(idx)) if self._fjac_free else self._fjac(x.copy(), p.copy())
        try:
            f1, A, P = out
        except (TypeError, ValueError):
            raise ProblemDefinitionError("f_and_jacobians must return a triple (f, f_x, f_p)") from None
        f1, A, P = (np.asarray(a, dtype=float) for a in (f1, A, P))
        wp = len(idx) if self._fjac_free else p.size
        for nm, a, shape in (("f", f1, (n,)), ("f_x", A, (n, n)), ("f_p", P, (n, wp))):
            if a.shape != shape:
                raise ProblemDefinitionError(f"f_and_jacobians(x0, p0): {nm} has shape {a.shape}, expected {shape}")
            if not np.all(np.isfinite(a)):
                raise ProblemDefinitionError(f"f_and_jacobians(x0, p0): {nm} is not finite: {a}")
        if not self._fjac_free:
            P = P[:, idx]
        # magnitude of the terms of f (near an equilibrium f itself is ~0): the scale of the rounding
        # differences between two codings of the same f
        scale = 1.0 + float(np.max(np.abs(f0))) + float(np.max(np.abs(A), initial=0.0)) * float(np.max(np.abs(x))) \
            + float(np.max(np.abs(P), initial=0.0)) * float(np.max(np.abs(p[idx]), initial=0.0))
        err = float(np.max(np.abs(f1 - f0)))
        if err > 1e-8 * scale:
            raise ProblemDefinitionError(f"f_and_jacobians(x0, p0) gives f = {f1}, but f(x0, p0) = {f0} "
                                         f"(difference {err:.3g})")
        for nm, user, mine in (("jac_x", jac_x, A), ("jac_p", jac_p, P)):
            if user is None:
                continue
            ref = np.asarray(user(x.copy(), p.copy()), dtype=float)
            ref = ref.reshape(n, n) if nm == "jac_x" else ref.reshape(n, -1)[:, idx]
            if not np.allclose(mine, ref, rtol=1e-8, atol=1e-8 * (1.0 + float(np.max(np.abs(ref), initial=0.0)))):
                raise ProblemDefinitionError(f"f_and_jacobians(x0, p0): its block differs from {nm}(x0, p0) "
                                             f"by {float(np.max(np.abs(mine - ref))):.3g}")
        self._check_derivatives(A, P, idx, "f_and_jacobians(x0, p0): f_x", "f_and_jacobians(x0, p0): f_p")

    def _checked_columns(self) -> list[int]:
        """Parameter columns the construction-time checks look at: those of ``free`` if set, else all."""
        names = [self.free] if isinstance(self.free, str) else list(self.free or ())
        if names and all(nm in self.param_names for nm in names):
            return [self.param_names.index(nm) for nm in names]
        return list(range(self.p0.size))

    def _check_user_jacobians(self) -> None:
        """Construction-time check of separately supplied ``jac_x`` / ``jac_p`` at ``(x0, p0)``: shapes,
        finiteness and every entry against a central difference (:meth:`_check_derivatives`)."""
        x, p, n = self.x0, self.p0, self.n
        A = P = None
        idx = self._checked_columns()
        if self._jac_x is not None:
            A = np.asarray(self._jac_x(x.copy(), p.copy()), dtype=float)
            if A.shape != (n, n):
                raise ProblemDefinitionError(f"jac_x(x0, p0) has shape {A.shape}, expected {(n, n)}")
        if self._jac_p is not None:
            P = self._user_jac_p(x.copy(), p.copy(), idx)
        for nm, a in (("jac_x", A), ("jac_p", P)):
            if a is not None and not np.all(np.isfinite(a)):
                raise ProblemDefinitionError(f"{nm}(x0, p0) is not finite: {a}")
        self._check_derivatives(A, P, idx, "jac_x(x0, p0)", "jac_p(x0, p0)")

    def _check_derivatives(self, A: np.ndarray | None, P: np.ndarray | None, idx: list[int], name_x: str,
                           name_p: str) -> None:
        r"""Every entry of ``A = f_x(x0, p0)`` and of ``P = f_p(x0, p0)[:, idx]`` (either may be
        ``None``: not checked) against a central difference of ``f`` along that coordinate with one
        Richardson extrapolation,

        .. math::  D(h) = \frac{f(z + h e_j) - f(z - h e_j)}{2h}, \qquad
                   \hat J_{:j} = \frac{4 D(h) - D(2h)}{3}, \qquad h = \epsilon^{1/5} \max(1, |z_j|)

        (truncation ``O(h^4 |D^5 f|)``, rounding ``~eps |f| / h``: about 1e-10 of the entries).  An
        entry is wrong when ``|J_ij - \hat J_ij| > 1e-6 (|J_ij| + |\hat J_ij|) + 1e-8 max_kl |J_kl| +
        100 eps max|f(z +- h e_j)|_i / h``: relative to the entry and to the matrix' magnitude, with the
        rounding of the difference itself; the first such entry (largest excess) is named in a
        :class:`ProblemDefinitionError` (row, column, supplied, estimated)."""
        x, p = self.x0, self.p0
        checks = []
        if A is not None:
            checks.append((A, name_x, [("x", j, j) for j in range(self.n)]))
        if P is not None:
            checks.append((P, name_p, [("p", i, c) for c, i in enumerate(idx)]))
        for J, label, cols in checks:
            jscale = float(np.max(np.abs(J), initial=0.0))
            worst = None
            for kind, j, c in cols:
                z = x if kind == "x" else p
                h = _EPS ** 0.2 * max(1.0, abs(float(z[j])))

                def at(t):
                    zz = z.copy()
                    zz[j] += t
                    return self.rhs(zz, p) if kind == "x" else self.rhs(x, zz)
                f1p, f1m, f2p, f2m = at(h), at(-h), at(2 * h), at(-2 * h)
                est = (8.0 * (f1p - f1m) - (f2p - f2m)) / (12.0 * h)
                fmag = np.maximum.reduce([np.abs(f1p), np.abs(f1m), np.abs(f2p), np.abs(f2m)])
                tol = 1e-6 * (np.abs(J[:, c]) + np.abs(est)) + 1e-8 * jscale + 100 * _EPS * fmag / h
                excess = np.abs(J[:, c] - est) - tol
                i = int(np.argmax(excess))
                if excess[i] > 0 and (worst is None or excess[i] > worst[0]):
                    col = j if kind == "x" else repr(self.param_names[j])
                    worst = (float(excess[i]), i, col, float(J[i, c]), float(est[i]))
            if worst is not None:
                _, i, col, sup, est_v = worst
                raise ProblemDefinitionError(
                    f"{label}[{i}, {col}] = {sup:.10g}, but a central difference of f gives {est_v:.10g} "
                    f"(row {i}, column {col}; pass check_jacobians=False to skip this check)")

    def _user_jac_p(self, x, p, idx) -> np.ndarray:
        """Columns ``idx`` of the user's ``jac_p`` (only those are requested when it takes ``free=``)."""
        if self._jac_p_free:
            return np.asarray(self._jac_p(x, p, free=list(idx)), dtype=float).reshape(self.n, len(idx))
        return np.asarray(self._jac_p(x, p), dtype=float).reshape(self.n, -1)[:, idx]

    def jacobians(self, x: np.ndarray, p: np.ndarray, idx: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        """``(f_x, f_p[:, idx])`` (f itself is not needed: with an analytic ``jac_x`` it is not evaluated;
        with ``f_and_jacobians`` one call of it, f thrown away, is cheaper than ``jac_x`` + ``jac_p``)."""
        if self._fjac is not None:
            return self._call_fjac(x, p, list(idx))[1:]
        if self._jac_x is not None:
            A = np.asarray(self._jac_x(x, p), dtype=float).reshape(self.n, self.n)
            if not idx:
                return A, np.zeros((self.n, 0))
            if self._jac_p is not None:
                return A, self._user_jac_p(x, p, idx)
            return A, self._fd_p(np.asarray(x, dtype=float), np.asarray(p, dtype=float), list(idx))
        return self.f_and_jacobians(x, p, idx)[1:]

    def _exact_jacobians(self) -> bool:
        return self._jac_x is not None or self.complex_safe

    def jac_dir(self, x: np.ndarray, p: np.ndarray, b: np.ndarray, idx: Sequence[int],
                base: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Directional derivative of ``(f_x, f_p[:, idx])`` along the state direction ``b`` (real),
        ``(d/de) (f_x, f_p)(x + e b, p)``, by one central difference (two Jacobian evaluations).
        With ``base = (f_x, f_p[:, idx])`` at ``(x, p)`` (already known) and exact Jacobians: a
        one-sided difference instead (one evaluation, ``h ~ eps^(1/2)``, relative error ~1e-8: for
        Newton matrices, whose accuracy only affects the convergence rate).

        With it, ``a^T (d f_x / d z_k) b = (a^T D_b [f_x f_p])_k`` for all unknowns ``z_k`` at once
        (symmetry of second derivatives) -- the gradient of a bilinear form of the Jacobian."""
        nb = float(np.linalg.norm(b))
        if nb == 0.0:
            return np.zeros((self.n, self.n)), np.zeros((self.n, len(idx)))
        if base is not None and self._exact_jacobians():
            h = _EPS ** 0.5 * max(1.0, float(np.linalg.norm(x))) / nb
            Ap, Pp = self.jacobians(x + h * b, p, idx)
            return (Ap - base[0]) / h, (Pp - base[1]) / h
        base = _EPS ** (1 / 3) if self._exact_jacobians() else 1e-4
        h = base * max(1.0, float(np.linalg.norm(x))) / nb
        Ap, Pp = self.jacobians(x + h * b, p, idx)
        Am, Pm = self.jacobians(x - h * b, p, idx)
        s = 0.5 / h
        return (Ap - Am) * s, (Pp - Pm) * s

    def _fd_p(self, x, p, idx) -> np.ndarray:
        P = np.empty((self.n, len(idx)))
        for k, i in enumerate(idx):
            if self.complex_safe:
                pc = p.astype(complex)
                pc[i] += 1j * _CS_H
                P[:, k] = self._rhs_c(x, pc).imag / _CS_H
                continue
            h = _EPS ** (1 / 3) * max(1.0, abs(p[i]))
            e = np.zeros(p.size)
            e[i] = h
            P[:, k] = (self.rhs(x, p + e) - self.rhs(x, p - e)) / (2 * h)
        return P

    # ------------------------------------------------- directional derivatives
    def ddir(self, x: np.ndarray, p: np.ndarray, ux: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
        """Directional derivative ``f_x(x,p) ux + f_p(x,p) up`` for real directions (one evaluation
        with complex step)."""
        ux = np.asarray(ux, dtype=float)
        if self._jac_x is not None:
            r = np.asarray(self._jac_x(x, p), dtype=float).reshape(self.n, self.n) @ ux
            if up is not None and np.any(up):
                r = r + self.jac_p(x, p) @ up
            return r
        if self.complex_safe:
            pc = p if up is None else p + 1j * _CS_H * np.asarray(up, dtype=float)
            return self._rhs_c(x + 1j * _CS_H * ux, pc).imag / _CS_H
        nu = float(np.linalg.norm(ux)) + (0.0 if up is None else float(np.linalg.norm(up)))
        if nu == 0.0:
            return np.zeros(self.n)
        h = _EPS ** (1 / 3) * max(1.0, float(np.linalg.norm(x))) / nu
        dp = 0.0 if up is None else h * np.asarray(up, dtype=float)
        return (self.rhs(x + h * ux, p + dp) - self.rhs(x - h * ux, p - dp)) / (2 * h)

    def _ddir_c(self, x, p, u, up=None) -> np.ndarray:
        """Directional derivative for a complex direction (by linearity)."""
        u = np.asarray(u)
        if np.iscomplexobj(u):
            upr = None if up is None else np.real(up)
            upi = None if up is None else np.imag(up)
            return self.ddir(x, p, u.real, upr) + 1j * self.ddir(x, p, u.imag, upi)
        return self.ddir(x, p, u, up)

    def _step(self, x, order: int) -> float:
        # central differences of an exact derivative with one Richardson extrapolation (error O(h^4)):
        # optimal h ~ eps^(1/5) for B, eps^(1/6) for C
        return (_EPS ** (1 / 5) if order == 2 else _EPS ** (1 / 6)) * max(1.0, float(np.linalg.norm(x)) ** 0.5)

    def B(self, x: np.ndarray, p: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Bilinear form ``B(u, v) = sum_jk d2f/dx_j dx_k u_j v_k`` (complex u, v allowed).

        Central difference of ``f_x u`` along ``v`` with Richardson extrapolation (h, 2h)."""
        v = np.asarray(v)
        if np.iscomplexobj(v):
            return self.B(x, p, u, v.real) + 1j * self.B(x, p, u, v.imag)
        nv = float(np.linalg.norm(v))
        if nv == 0.0:
            return np.zeros(self.n, dtype=complex if np.iscomplexobj(u) else float)
        if self._jac_x is not None:
            return self.dA(x, p, v) @ u
        h = self._step(x, 2) / nv

        def d(hh):
            return (self._ddir_c(x + hh * v, p, u) - self._ddir_c(x - hh * v, p, u)) / (2 * hh)
        return (4 * d(h) - d(2 * h)) / 3

    def dA(self, x: np.ndarray, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``D_v f_x = (d/de) f_x(x + e v, p)`` (real ``v``), so that ``B(u, v) = dA(v) u`` for any u:
        the central difference of the Jacobian with Richardson extrapolation (h, 2h) that :meth:`B`
        uses, as a matrix (4 Jacobian evaluations serve every ``u``, complex ones included)."""
        v = np.asarray(v, dtype=float)
        nv = float(np.linalg.norm(v))
        if nv == 0.0:
            return np.zeros((self.n, self.n))
        h = self._step(x, 2) / nv
        jx = self.jac_x

        def d(hh):
            return (jx(x + hh * v, p) - jx(x - hh * v, p)) / (2 * hh)
        return (4 * d(h) - d(2 * h)) / 3

    def dA_fast(self, x: np.ndarray, p: np.ndarray, u: np.ndarray, v: np.ndarray, A0: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(D_u f_x, D_v f_x, D_uu f_x + D_vv f_x)`` from the four Jacobians at ``x +- h u``,
        ``x +- h v`` (``h ~ eps^(1/4)``: relative error ~1e-8 for all three; analytic ``jac_x``;
        ``A0 = f_x(x)`` if known)."""
        jx = self.jac_x
        if A0 is None:
            A0 = jx(x, p)
        out = []
        D2 = np.zeros((self.n, self.n))
        for w in (u, v):
            nw = float(np.linalg.norm(w))
            if nw == 0.0:
                out.append(np.zeros((self.n, self.n)))
                continue
            h = _EPS ** (1 / 4) * max(1.0, float(np.linalg.norm(x)) ** 0.5) / nw
            Ap, Am = jx(x + h * w, p), jx(x - h * w, p)
            out.append((Ap - Am) / (2 * h))
            D2 += (Ap - 2.0 * A0 + Am) / (h * h)
        return out[0], out[1], D2

    def dA_d2A(self, x: np.ndarray, p: np.ndarray, u: np.ndarray, v: np.ndarray, A0: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(D_u f_x, D_v f_x, D_uu f_x + D_vv f_x)`` (real ``u, v``) from the eight Jacobians at
        ``x +- h u, x +- 2h u, x +- h v, x +- 2h v`` (and ``f_x(x)``, pass it as ``A0``): central first
        and second differences, each with one Richardson extrapolation (error O(h^4)), with the common
        step ``h = eps^(1/6) max(1, |x|^(1/2))`` of :meth:`d2A` (relative error ~1e-11 for all three:
        the accuracy of :meth:`dA` + :meth:`d2A` at 9 Jacobian evaluations instead of 17)."""
        jx = self.jac_x
        if A0 is None:
            A0 = jx(x, p)
        out = []
        D2 = np.zeros((self.n, self.n))
        for w in (u, v):
            w = np.asarray(w, dtype=float)
            nw = float(np.linalg.norm(w))
            if nw == 0.0:
                out.append(np.zeros((self.n, self.n)))
                continue
            h = self._step(x, 3) / nw
            a1, m1 = jx(x + h * w, p), jx(x - h * w, p)
            a2, m2 = jx(x + 2 * h * w, p), jx(x - 2 * h * w, p)
            out.append((8.0 * (a1 - m1) - (a2 - m2)) / (12.0 * h))
            D2 += (16.0 * (a1 + m1) - (a2 + m2) - 30.0 * A0) / (12.0 * h * h)
        return out[0], out[1], D2

    def d2A(self, x: np.ndarray, p: np.ndarray, v: np.ndarray, w: np.ndarray, A0: np.ndarray | None = None) -> np.ndarray:
        """``D_v D_w f_x`` (real ``v, w``) so that ``C(u, v, w) = d2A(v, w) u``: the mixed central
        difference of the Jacobian with Richardson extrapolation that :meth:`C` uses.  For ``v = w``
        the two middle evaluations are ``f_x(x)`` (pass it as ``A0`` to save them)."""
        v, w = np.asarray(v, dtype=float), np.asarray(w, dtype=float)
        nv, nw = float(np.linalg.norm(v)), float(np.linalg.norm(w))
        if nv == 0.0 or nw == 0.0:
            return np.zeros((self.n, self.n))
        vv, ww = v / nv, w / nw
        jx = self.jac_x
        same = bool(np.array_equal(vv, ww))
        if same and A0 is None:
            A0 = jx(x, p)

        def d(h):
            a, b = h * vv, h * ww
            if same:
                mid = 2.0 * A0
            else:
                mid = jx(x + a - b, p) + jx(x - a + b, p)
            return (jx(x + a + b, p) - mid + jx(x - a - b, p)) / (4 * h * h)
        h = self._step(x, 3)
        return (4 * d(h) - d(2 * h)) / 3 * (nv * nw)

    def C(self, x: np.ndarray, p: np.ndarray, u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Trilinear form ``C(u, v, w)`` (third derivative of f in x), complex arguments allowed.

        Mixed central difference of ``f_x u`` along ``v`` and ``w`` with Richardson extrapolation."""
        v, w = np.asarray(v), np.asarray(w)
        if np.iscomplexobj(v):
            return self.C(x, p, u, v.real, w) + 1j * self.C(x, p, u, v.imag, w)
        if np.iscomplexobj(w):
            return self.C(x, p, u, v, w.real) + 1j * self.C(x, p, u, v, w.imag)
        nv, nw = float(np.linalg.norm(v)), float(np.linalg.norm(w))
        if nv == 0.0 or nw == 0.0:
            return np.zeros(self.n, dtype=complex if np.iscomplexobj(u) else float)
        if self._jac_x is not None:
            return self.d2A(x, p, v, w) @ u
        vv, ww = v / nv, w / nw

        def d(h):
            a, b = h * vv, h * ww
            return (self._ddir_c(x + a + b, p, u) - self._ddir_c(x + a - b, p, u)
                    - self._ddir_c(x - a + b, p, u) + self._ddir_c(x - a - b, p, u)) / (4 * h * h)
        h = self._step(x, 3)
        return (4 * d(h) - d(2 * h)) / 3 * (nv * nw)

    def B_full(self, y: np.ndarray, idx: Sequence[int], p: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Second derivative in the extended space ``y = (x, p[idx])`` (real u, v), for branch switching."""
        n = self.n
        idx = list(idx)

        def split(yy):
            pp = p.copy()
            pp[idx] = yy[n:]
            return yy[:n], pp

        def dd(yy, uu):
            xx, pp = split(yy)
            up = np.zeros(p.size)
            up[idx] = uu[n:]
            return self.ddir(xx, pp, uu[:n], up)

        nv = float(np.linalg.norm(v))
        h = self._step(y[:n], 2) / max(nv, 1e-300)
        return (dd(y + h * v, u) - dd(y - h * v, u)) / (2 * h)

r"""Correctors: Moore-Penrose (MatCont) and hyperplane-constrained Newton.

**Moore-Penrose corrector** (MatCont's ``newtcorr``): from the prediction ``z`` and the tangent ``v``
iterate

.. math::  \begin{pmatrix} F_z(z) \\ v^T \end{pmatrix} \begin{pmatrix} \Delta z & \Delta v \end{pmatrix}
           = \begin{pmatrix} F(z) & F_z(z) v \\ 0 & 0 \end{pmatrix}, \quad
           z \leftarrow z - \Delta z,\; v \leftarrow (v - \Delta v)/\|v - \Delta v\|,

which converges to the point of the curve nearest to the prediction (minimum-norm correction) and
updates the tangent at the same time.  The first ``max_newton_iters`` iterations use a fresh
Jacobian, later ones reuse it (Newton-chord).  Converged when ``|dz| < var_tol`` and
``|F| < fun_tol`` (the last correction, and the residual at the corrected point).  At the converged
point the exact unit tangent and the branch-point determinant come from a third right-hand side
``e_N`` of the same bordered solve with the fresh Jacobian (:func:`~.predictor.tangent_det`).

**Hyperplane corrector** (used to locate special points): Newton on
``F(z) = 0, d^T (z - z_pred) = 0`` for a fixed direction ``d``, so that a scalar ``s`` along a chord
parametrises the curve between two computed points.

**Structured Jacobians.** A Jacobian that is not a plain ``numpy.ndarray`` (e.g. the limit cycles'
:class:`~.collocation.CollocationJacobian`) provides ``dot(v)``, ``sum()``, ``np.asarray(J)`` and
``bordered(c)``, the factorisation of ``[J; c^T]`` with ``solve(R)`` and ``det()``: every corrector
here (and :func:`tangent` / :func:`tangent_det`) then solves its bordered systems through it -- the
same equations, solved by the structure (condensation) instead of a dense LU; the minimum-norm step
of :func:`gauss_newton` is then the bordered solve ``[J; t^T] dz = (F, 0)`` with ``t`` the null
vector of ``J`` (``dz`` orthogonal to ``t``, in the row space of ``J``: the minimum-norm solution
of ``J dz = F``), not a least-squares solve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import predictor
from .linalg import lu_det, norm, solve, solve_lu, unit_last

ResJac = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
Res = Callable[[np.ndarray], np.ndarray]


@dataclass(slots=True)
class Correction:
    """Result of a corrector call.

    From :func:`moore_penrose`: ``F``, ``J``, the unit tangent ``v`` and ``det = det([J; v^T])`` (``v``
    and ``det`` ``None`` in the rare case of a singular bordered matrix) are those at ``z_eval``, the
    last iterate, whose Newton-corrected successor (the solve that tested convergence there) is the
    returned point ``z``, less than ``var_tol`` away (``z_eval is None``: ``z`` itself)."""

    ok: bool
    z: np.ndarray
    F: np.ndarray | None = None
    J: np.ndarray | None = None
    v: np.ndarray | None = None
    iterations: int = 0
    reason: str = ""
    det: float | None = None
    first_correction: float = math.inf
    z_eval: np.ndarray | None = None


def moore_penrose(resjac: ResJac, res: Res, z: np.ndarray, v: np.ndarray, fun_tol: float, var_tol: float,
                  max_iters: int, max_newton_iters: int, J0: np.ndarray | None = None,
                  posterior: bool = False) -> Correction:
    """Moore-Penrose corrector from prediction ``z`` with tangent guess ``v`` (see module docstring).

    Each iteration solves ``[F_z; v^T] (dz, t_raw, dv) = (F, e_N, F_z v)`` with one factorisation of
    the bordered matrix: ``t_raw`` is the tangent of the point being tested (:func:`_accepted`), so a
    converged point costs no extra solve; an iteration that can end the correction (converged, or a
    posterior candidate) leaves ``dv`` out and solves for it only if the point is not accepted.  An
    accepted iterate is returned with its last Newton step applied (``z - dz``, distance to the curve
    ``O(|dz|^2)``: smooth points, hence good extrapolated predictions), ``F``, ``J``, tangent and
    determinant being those of the iterate (``Correction.z_eval``): an analysis that differences
    against ``J`` is done there.

    **Bordered factorisation**: one interface for both kinds of Jacobian (:func:`_bordered`): a dense
    ``F_z`` is written into one ``N x N`` matrix kept across the iterations (its border row ``v^T``
    refreshed, its Jacobian rows only when the Jacobian is), solved by LAPACK's LU, the factors ``(lu,
    piv)``; a structured one (module docstring) factorises ``J.bordered(v)``.

    **Jacobian refresh** (the chord rule): a dense ``F_z`` is fresh for the first ``max_newton_iters``
    iterations, reused after them (Newton-chord).  A structured one, whose evaluation costs several
    residuals (its condensation is kept), is refreshed only where it pays: after a fresh iteration the
    next ones are chord iterations with that Jacobian while they contract, ``rho = |dz_k| / |dz_{k-1}|
    <= 1/4``; it is refreshed when they do not, after ``max_newton_iters`` chord iterations in a row,
    and at the iterate whose remaining distance to the curve, estimated as ``rho |dz_k|`` (linear
    convergence of the chord), is below ``var_tol`` -- where the posterior test then needs it.  Either
    way the accepted iterate has its own Jacobian.

    ``J0`` (optional): a Jacobian for the first iteration instead of a fresh one -- a chord start from
    a nearby curve point's Jacobian, worth it when the prediction is already within ~``var_tol`` of
    the curve (one residual instead of residual + Jacobian); the fresh-Jacobian iterations follow it.
    ``v`` must then be the unit null vector of ``J0`` (the tangent at that point), so that the first
    iteration's tangent update ``J0 v = 0`` vanishes and is skipped.

    ``posterior``: also converged at an iterate ``z`` whose own correction ``dz``, computed with the
    fresh Jacobian at ``z``, is below ``var_tol`` while ``|F(z)| < fun_tol`` (the size of ``dz`` is
    the Newton estimate of ``z``'s distance to the curve, the same bound the usual test puts on the
    step that led to the point), which saves the evaluation at the corrected point; without ``J0``
    the iterate can be the prediction itself (one evaluation, one solve).  The reported
    ``iterations`` count that correction, as the usual test would.

    ``Correction.first_correction`` is ``|dz|`` of the first iteration: the prediction's distance to
    the curve (a caller decides from it whether a chord start is worth it next time)."""
    z = z.copy()
    N = z.size
    A = np.empty((N, N))        # the dense bordered matrix [F_z; v^T], refreshed in place
    J = None
    fn = dz_norm = prev = first = math.inf
    it0 = 0
    adaptive = False            # the structured Jacobian's chord rule (docstring)
    if J0 is not None:          # the chord iteration: J0 v = 0, so only the point is corrected
        F = res(z)
        fn = norm(F)
        if not math.isfinite(fn):
            return Correction(False, z, iterations=0, reason="non-finite residual or Jacobian")
        rhs = np.zeros(N)
        rhs[:-1] = F
        try:
            dz = _bordered(J0, v, A, True, rhs)[0]
        except np.linalg.LinAlgError:
            return Correction(False, z, iterations=0, reason="singular corrector matrix")
        z -= dz
        dz_norm = prev = first = norm(dz)
        if not math.isfinite(dz_norm):
            return Correction(False, z, iterations=0, reason="non-finite residual or Jacobian")
        it0 = 1
    R = np.zeros((N, 3))        # right-hand sides [F, 0, F_z v; 0, 1, 0]
    R[-1, 1] = 1.0
    refresh = True
    chords = 0
    for it in range(it0, max_iters + 1):
        fresh = J is None or (refresh if adaptive else it - it0 < max_newton_iters)
        if fresh:
            F, J = resjac(z)
            adaptive = type(J) is not np.ndarray
        else:
            F = res(z)
        fn = norm(F)
        if not math.isfinite(fn):
            return Correction(False, z, iterations=it, reason="non-finite residual or Jacobian")
        converged = it > 0 and dz_norm < var_tol and fn < fun_tol
        if converged and not fresh:
            F, J = resjac(z)    # the accepted point's own Jacobian
            fresh = True
        if it == max_iters and not converged:
            break
        R[:-1, 0] = F
        # an iteration that may be the last one solves for (dz, t_raw) only: F_z v (the tangent
        # update) is wanted when it is not
        final = converged or (posterior and fresh and fn < fun_tol)
        try:
            if not final:
                R[:-1, 2] = J.dot(v)
            sol, factors = _bordered(J, v, A, fresh, R[:, :2] if final else R)
        except np.linalg.LinAlgError:
            if converged and math.isfinite(J.sum()):
                return Correction(True, z, F, J, None, it, first_correction=first)   # the caller's tangent fallback
            return Correction(False, z, iterations=it, reason="singular corrector matrix")
        if converged:
            return _accepted(z, sol[:, 0], F, J, sol[:, 1], factors, it, first)
        dz = sol[:, 0]
        if final:
            dzp = norm(dz)
            if first == math.inf:
                first = dzp
            if dzp < var_tol:
                return _accepted(z, dz, F, J, sol[:, 1], factors, it + 1, first)
            R[:-1, 2] = J.dot(v)
            # (not accepted after all: the tangent update by a second solve)
            dv = solve(A, R[:, 2]) if type(factors) is tuple else factors.solve(R[:, 2])
        else:
            dv = sol[:, 2]
        v = v - dv
        nv = norm(v)
        v /= nv
        z -= dz
        dz_norm = norm(dz)
        if first == math.inf:
            first = dz_norm
        if not math.isfinite(dz_norm + nv):     # a non-finite Jacobian poisons the solution
            return Correction(False, z, iterations=it, reason="non-finite residual or Jacobian")
        if it >= 2 and dz_norm > 2.0 * prev:
            return Correction(False, z, iterations=it + 1, reason=f"corrector diverging (|dz| = {dz_norm:.2e})")
        if adaptive:
            if fresh:
                # Newton's step: the next error is ~|dz|^2-small, a chord iteration goes on from here
                # unless this step is below var_tol already (its successor is then the final iterate)
                chords = 0
                refresh = dz_norm < var_tol
            else:
                chords += 1
                rho = dz_norm / prev if prev > 0.0 else 1.0
                refresh = rho > 0.25 or rho * dz_norm < var_tol or chords >= max_newton_iters
        prev = dz_norm
    return Correction(False, z, iterations=max_iters,
                      reason=f"no convergence in {max_iters} corrector iterations (|F| = {fn:.2e}, |dz| = {dz_norm:.2e})")


def _bordered(J, v: np.ndarray, A: np.ndarray, fresh: bool, R: np.ndarray):
    """``(X, factors)`` with ``[J; v^T] X = R``: the bordered factorisation of :func:`moore_penrose`.
    Dense ``J``: written into ``A`` (its rows only when ``fresh``, the border always), LAPACK's LU,
    ``factors = (lu, piv)``; structured: ``factors = J.bordered(v)`` (``solve``, ``det``)."""
    if type(J) is np.ndarray:
        if fresh:
            A[:-1] = J
        A[-1] = v
        return solve_lu(A, R)
    factors = J.bordered(v)
    return factors.solve(R), factors


def _accepted(z_eval: np.ndarray, dz: np.ndarray, F: np.ndarray, J: np.ndarray, t_raw: np.ndarray, factors,
              it: int, first: float) -> Correction:
    """The successful :class:`Correction` at the iterate ``z_eval`` (where ``F``, ``J`` were evaluated)
    with its Newton step ``dz`` applied, with the unit tangent ``t`` oriented along ``v`` and
    ``det([J; t^T])``, from ``[J; v^T] t_raw = e_N`` (solved with the iteration's factors):
    ``t = t_raw/|t_raw|``, ``det([J; t^T]) = |t_raw| det([J; v^T])`` (see :func:`~.predictor.tangent_det`)."""
    z = z_eval - dz
    nt = norm(t_raw)
    if not math.isfinite(nt) or nt == 0.0:
        if not math.isfinite(J.sum()):
            return Correction(False, z, iterations=it, reason="non-finite residual or Jacobian")
        return Correction(True, z, F, J, None, it, first_correction=first, z_eval=z_eval)   # tangent fallback
    d = lu_det(factors) if type(factors) is tuple else factors.det()
    return Correction(True, z, F, J, t_raw / nt, it, "", float(d) * nt, first, z_eval)


def hyperplane_newton(resjac: ResJac, z_pred: np.ndarray, d: np.ndarray, tol: float = 1e-12,
                      max_iters: int = 20, accept_tol: float = 1e-7, *, z_start: np.ndarray | None = None,
                      J0: np.ndarray | None = None, partial: Callable | None = None,
                      final_full: bool = True) -> Correction:
    """Newton on ``F(z) = 0, d.(z - z_pred) = 0`` to tight tolerance.

    Stops when ``|dz| < tol (1 + |z|)``; if the iteration stalls (e.g. finite-difference Jacobians)
    the point is still accepted when ``|F| < accept_tol``.

    Warm start / Newton-chord (all optional): the iteration starts from ``z_start`` (default
    ``z_pred``, which only defines the hyperplane); with ``J0`` (the Jacobian at a nearby curve
    point) and ``partial(z, J) -> (F, J')`` (the residual and ``J`` with its cheap rows refreshed at
    ``z``, see :meth:`~.engine.CurveSystem.partial_jacobian`) the iterations reuse the expensive rows
    of ``J0`` and fall back to full Jacobians when the contraction is poor (``|dz|`` not reduced by
    4x).  ``final_full=False`` returns the partial Jacobian at the converged point (exact cheap rows,
    stale others; ``Correction.v`` is then ``None`` and ``reason == 'partial'``).
    """
    z = (z_pred if z_start is None else z_start).copy()
    N = z.size
    rhs = np.empty(N)
    best = None
    chord = J0 is not None and partial is not None
    J = J0
    prev = np.inf
    A = np.empty((N, N))
    A[-1] = d
    for it in range(max_iters):
        if chord:
            F, J = partial(z, J)
        else:
            F, J = resjac(z)
        fn = norm(F)
        if not (math.isfinite(fn) and math.isfinite(J.sum())):
            break
        if best is None or fn < best[0]:
            best = (fn, z.copy(), F, J, chord)
        rhs[:-1] = F
        rhs[-1] = d @ (z - z_pred)
        try:
            dz = _bordered(J, d, A, True, rhs)[0]
        except np.linalg.LinAlgError:
            if type(J) is not np.ndarray:   # (a dense J is in A already)
                A[:-1] = np.asarray(J)
            dz = np.linalg.lstsq(A, rhs, rcond=None)[0]
        z = z - dz
        dn = norm(dz)
        if dn < tol * (1.0 + norm(z)):
            if chord and not final_full:
                F, J = partial(z, J)
                return Correction(True, z, F, J, None, it + 1, reason="partial")
            F, J = resjac(z)
            return Correction(True, z, F, J, None, it + 1)
        if chord and it >= 1 and dn > 0.25 * prev:
            chord = False           # slow contraction: fresh Jacobians from now on
        prev = dn
    if best is not None and best[0] < accept_tol:
        if best[4] and final_full:
            F, J = resjac(best[1])
            return Correction(True, best[1], F, J, None, max_iters)
        return Correction(True, best[1], best[2], best[3], None, max_iters, reason="partial" if best[4] else "")
    return Correction(False, z, iterations=max_iters, reason="hyperplane Newton did not converge")


def gauss_newton(resjac: ResJac, z: np.ndarray, tol: float, max_iters: int) -> Correction:
    """Minimum-norm Newton for an under-determined start point correction: ``dz = lstsq(F_z, F)`` for a
    dense Jacobian; for a structured one (module docstring) the bordered solve ``[F_z; t^T] dz = (F, 0)``
    with ``t`` its null vector (``[F_z; t_ref^T] t = e_N``, ``t_ref`` the previous iteration's ``t``,
    first the last unit vector), the same minimum-norm step without a least-squares solve."""
    z = z.copy()
    fn = np.inf
    t_ref = None
    for it in range(max_iters):
        F, J = resjac(z)
        if not (np.all(np.isfinite(F)) and math.isfinite(J.sum())):
            return Correction(False, z, iterations=it, reason="non-finite residual")
        fn = float(np.linalg.norm(F))
        dz = None
        if type(J) is not np.ndarray:
            dz, t_ref = _minimum_norm_step(J, F, t_ref)
        if dz is None:
            dz = np.linalg.lstsq(np.asarray(J), F, rcond=None)[0]
        z = z - dz
        if fn < tol and np.linalg.norm(dz) < tol * (1 + np.linalg.norm(z)):
            F, J = resjac(z)
            return Correction(True, z, F, J, None, it + 1)
    F, J = resjac(z)
    fn = float(np.linalg.norm(F))
    if fn < tol:
        return Correction(True, z, F, J, None, max_iters)
    return Correction(False, z, F, J, None, max_iters, reason=f"|F| = {fn:.2e}")


def _minimum_norm_step(J, F: np.ndarray, t_ref: np.ndarray | None) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(dz, t)``: the minimum-norm solution of ``J dz = F`` by two bordered solves of a structured
    ``J`` (:func:`gauss_newton`), and the unit null vector ``t``; ``(None, t_ref)`` when a bordered
    matrix is singular (the caller then uses least squares)."""
    N = J.shape[1]
    ref = unit_last(N) if t_ref is None else t_ref
    try:
        t = J.bordered(ref).solve(unit_last(N))
        nt = norm(t)
        if not (math.isfinite(nt) and nt > 0.0):
            return None, t_ref
        t = t / nt
        rhs = np.zeros(N)
        rhs[:-1] = F
        dz = J.bordered(t).solve(rhs)
    except np.linalg.LinAlgError:
        return None, t_ref
    return (dz, t) if math.isfinite(norm(dz)) else (None, t_ref)


def tangent_det(J, t_ref: np.ndarray, with_det: bool = True) -> tuple[np.ndarray, float | None]:
    """:func:`~.predictor.tangent_det` (the unit null vector of ``J`` along ``t_ref`` and
    ``det([J; t^T])``), by ``J.bordered`` for a structured Jacobian (module docstring);
    ``with_det=False``: the determinant of a structured Jacobian is not computed (``None``: for the
    collocation Jacobian it costs a factorisation of every interval's block)."""
    if type(J) is np.ndarray:
        return predictor.tangent_det(J, t_ref)
    try:
        factors = J.bordered(t_ref)
        t = factors.solve(unit_last(J.shape[1]))
        nt = norm(t)
        if math.isfinite(nt) and nt > 0.0:
            return t / nt, (float(factors.det()) * nt if with_det else None)
    except np.linalg.LinAlgError:
        pass
    return predictor.tangent_det(np.asarray(J), t_ref)


def tangent(J, t_ref: np.ndarray) -> np.ndarray:
    """Unit null vector of ``J`` oriented along ``t_ref`` (:func:`tangent_det` without the determinant)."""
    return tangent_det(J, t_ref, False)[0]

"""The closed-loop equations of the CDPR, written once, and every evaluation path generated from them.

The model (MODEL.md), per cable k with A_k its winder:
  d_k = |q − A_k|,  u_k = (q − A_k)/d_k,  J_k = u_k/R (row k of J(q)),  c_k = (|q̇|² − (u_k·q̇)²)/(R d_k) = (J̇ q̇)_k,
  Γ_k = (Γ_c,k + Kr_k·q_r) + Kp_k·q + Kd_k·q̇ (+ Ki_k·I)     (unilateral cables: Γ_k ← max(Γ_k, 0)),
  t_k = I c_k + Γ_k,   h = −Σ_k J_k t_k − b q̇ = −Σ_k u_k (t_k/R) − b q̇,
  M = m I₂ + I Σ_k J_k J_kᵀ = m I₂ + s Σ_k u_k u_kᵀ (s = I/R²),   q̈ = a = M⁻¹ h,
  ẋ = f(x, q_r) = (q̇, a)  (PD: x = (q, q̇)),   (q̇, a, q − q_r)  (PID: x = (q, q̇, I), İ = q − q_r).
Its analytic Jacobians, with P_k = I₂ − u_k u_kᵀ (∂u_k/∂q = P_k/d_k):
  ∂c_k/∂q = −(2 (u_k·q̇) P_k q̇ + (q̇ᵀP_k q̇) u_k)/(R d_k²),   ∂c_k/∂q̇ = 2 P_k q̇/(R d_k),
  ∂a/∂q  = −M⁻¹ Σ_k [e_k P_k + u_k g_kᵀ],   e_k = t_k/(R d_k) + s (u_k·a)/d_k,
                                             g_k = (I ∂c_k/∂q + Kp_k)/R + s P_k a/d_k
  (the t-term merges ∂(I Jᵀc)/∂q|_c and ∂(JᵀΓ)/∂q|_Γ, which share ∂u/∂q = P/d; the s-terms are
  ∂(M a)/∂q at fixed a),
  ∂a/∂q̇ = M⁻¹ (−Σ_k u_k (I ∂c_k/∂q̇ + Kd_k)ᵀ/R − b I₂),
  ∂a/∂q_r = −M⁻¹ Σ_k J_k Kr_kᵀ,   ∂a/∂I = −M⁻¹ Σ_k J_k Ki_kᵀ.

These formulas exist exactly once, as the straight-line program :data:`PROGRAM` below (one statement a
line, Python syntax; a name ending in ``_k`` is a per-cable quantity, ``SUM(e_k)`` the sum over the
cables in cable order, ``LIN(c_k * x + …)`` a linear combination of consecutive inputs with per-cable
constants: the control law).  A change of the model is an edit of :data:`PROGRAM` (and of this docstring):
its f statements, and the Jacobian statements derived from them by hand right below, which
tests/model/test_closed_loop.py checks against complex steps of f.
Every evaluation path is Python source generated from it on first use (:func:`generated_source` shows
it): generated rather than written out, because the fast paths must stay unrolled for speed and
hand-unrolled copies next to a reference, held together by tests, meant one change of the model in four
places.  Two forms:

* **scalar** (one real state as Python floats): every per-cable statement unrolled for the cables
  (``d_0, d_1, d_2``), the gains, winders and constants bound as closure variables.  Numpy's per-call
  overhead on 2-vectors is ~10x this arithmetic, and a loop over a cable table or a helper call per
  cable costs ~25 % more: this is the hot path of the engine's curves, of the Newton steps and of the
  real-time plant (whose field also hoists the reference term Γ_c + Kr q_r out of the call, the
  reference being fixed between steps).
* **array** (numpy, broadcasting over leading dimensions, complex-step safe): the per-cable quantities
  are arrays over a last axis of cables, ``SUM`` adds their columns in cable order, ``LIN`` is one matrix
  product, and every temporary is released after its last use (they are as large as the batch: memory
  reused while in cache halves the time on 5000 states).  Used for batches (feasibility, certification)
  and complex steps (∂f/∂p columns, the certification's eigenvalues).

Both forms perform the same operations in the same order but for ``LIN``, whose few multiply-adds BLAS
may fuse or reorder: they agree to rounding (tests/model/test_model_fast_paths.py checks this, and f
against an independent vector form of the model, to the bit on batches; tests/model/test_closed_loop.py
checks the Jacobians against complex steps).  :class:`LoopEquations` binds one
set of gains and physical constants: it is the one object the model is asked for f, f and its
Jacobians, the scalar fast paths, the torques and the plant's float field
(:class:`~.closed_loop.ClosedLoop` and :class:`~.vector_field.CDPRVectorField` both evaluate through it).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from functools import lru_cache
from typing import Sequence

import numpy as np

from .controllers import Gains

# ----------------------------------------------------------------------------- the model, once
#: (tag, statement).  Tags: "" always; "pid" / "pd" one controller only; "uni" unilateral cables only;
#: "const" depends on the constants only (the scalar form computes it once, when it binds them); "ref"
#: depends on the reference and the constants only (hoisted out of the plant's field, whose reference is
#: fixed); "jac" the Jacobians only.
PROGRAM: tuple[tuple[str, str], ...] = (
    ("", "vv = v0 * v0 + v1 * v1"),
    ("ref", "gr_k = gc_k + LIN(k0_k * r0 + k1_k * r1)"),
    ("", "dx_k = q0 - w0_k"),
    ("", "dy_k = q1 - w1_k"),
    ("", "d_k = sqrt(dx_k * dx_k + dy_k * dy_k)"),
    ("", "u0_k = dx_k / d_k"),
    ("", "u1_k = dy_k / d_k"),
    ("", "uv_k = u0_k * v0 + u1_k * v1"),
    ("pd", "gam_k = gr_k + LIN(p0_k * q0 + p1_k * q1 + d0_k * v0 + d1_k * v1)"),
    ("pid", "gam_k = gr_k + LIN(p0_k * q0 + p1_k * q1 + d0_k * v0 + d1_k * v1 + j0_k * i0 + j1_k * i1)"),
    ("uni", "gam_k = max(gam_k, 0.0)"),
    ("const", "s = inertia / (R * R)"),
    ("", "vpv_k = vv - uv_k * uv_k"),
    ("", "Rd_k = R * d_k"),
    ("", "tR_k = (inertia * (vpv_k / Rd_k) + gam_k) / R"),
    ("", "h0 = -SUM(u0_k * tR_k) - b * v0"),
    ("", "h1 = -SUM(u1_k * tR_k) - b * v1"),
    ("", "m00 = m + s * SUM(u0_k * u0_k)"),
    ("", "m01 = s * SUM(u0_k * u1_k)"),
    ("", "m11 = m + s * SUM(u1_k * u1_k)"),
    ("", "det = m00 * m11 - m01 * m01"),
    ("", "a0 = (m11 * h0 - m01 * h1) / det"),
    ("", "a1 = (m00 * h1 - m01 * h0) / det"),
    # ---- Jacobians
    ("jac", "pv0_k = v0 - uv_k * u0_k"),
    ("jac", "pv1_k = v1 - uv_k * u1_k"),
    ("jac", "fq_k = -inertia / (Rd_k * d_k)"),
    ("jac", "fv_k = 2.0 * inertia / Rd_k"),
    ("jac", "ua_k = u0_k * a0 + u1_k * a1"),
    ("jac", "e_k = tR_k / d_k + s * ua_k / d_k"),
    ("jac", "g0_k = (fq_k * (2.0 * uv_k * pv0_k + vpv_k * u0_k) + p0_k) / R + s * (a0 - ua_k * u0_k) / d_k"),
    ("jac", "g1_k = (fq_k * (2.0 * uv_k * pv1_k + vpv_k * u1_k) + p1_k) / R + s * (a1 - ua_k * u1_k) / d_k"),
    ("jac", "cv0_k = (fv_k * pv0_k + d0_k) / R"),
    ("jac", "cv1_k = (fv_k * pv1_k + d1_k) / R"),
    ("jac", "rq00 = -SUM((1.0 - u0_k * u0_k) * e_k + u0_k * g0_k)"),
    ("jac", "rq01 = -SUM(u0_k * g1_k - u0_k * u1_k * e_k)"),
    ("jac", "rq10 = -SUM(u1_k * g0_k - u0_k * u1_k * e_k)"),
    ("jac", "rq11 = -SUM((1.0 - u1_k * u1_k) * e_k + u1_k * g1_k)"),
    ("jac", "rv00 = -SUM(u0_k * cv0_k) - b"),
    ("jac", "rv01 = -SUM(u0_k * cv1_k)"),
    ("jac", "rv10 = -SUM(u1_k * cv0_k)"),
    ("jac", "rv11 = -SUM(u1_k * cv1_k) - b"),
    ("jac", "n00 = m11 / det"),
    ("jac", "n01 = -m01 / det"),
    ("jac", "n11 = m00 / det"),
    ("jac", "A20 = n00 * rq00 + n01 * rq10"),
    ("jac", "A21 = n00 * rq01 + n01 * rq11"),
    ("jac", "A30 = n01 * rq00 + n11 * rq10"),
    ("jac", "A31 = n01 * rq01 + n11 * rq11"),
    ("jac", "A22 = n00 * rv00 + n01 * rv10"),
    ("jac", "A23 = n00 * rv01 + n01 * rv11"),
    ("jac", "A32 = n01 * rv00 + n11 * rv10"),
    ("jac", "A33 = n01 * rv01 + n11 * rv11"),
    ("jac", "kr00 = SUM(u0_k * k0_k) / R"),
    ("jac", "kr01 = SUM(u0_k * k1_k) / R"),
    ("jac", "kr10 = SUM(u1_k * k0_k) / R"),
    ("jac", "kr11 = SUM(u1_k * k1_k) / R"),
    ("jac", "B20 = -(n00 * kr00 + n01 * kr10)"),
    ("jac", "B21 = -(n00 * kr01 + n01 * kr11)"),
    ("jac", "B30 = -(n01 * kr00 + n11 * kr10)"),
    ("jac", "B31 = -(n01 * kr01 + n11 * kr11)"),
    ("jac pid", "ki00 = SUM(u0_k * j0_k) / R"),
    ("jac pid", "ki01 = SUM(u0_k * j1_k) / R"),
    ("jac pid", "ki10 = SUM(u1_k * j0_k) / R"),
    ("jac pid", "ki11 = SUM(u1_k * j1_k) / R"),
    ("jac pid", "A24 = -(n00 * ki00 + n01 * ki10)"),
    ("jac pid", "A25 = -(n00 * ki01 + n01 * ki11)"),
    ("jac pid", "A34 = -(n01 * ki00 + n11 * ki10)"),
    ("jac pid", "A35 = -(n01 * ki01 + n11 * ki11)"),
)

#: The per-cable constants, in the order of :func:`cable_table` (j0, j1: Ki, PID only).
CABLE_CONSTANTS: tuple[str, ...] = ("w0", "w1", "gc", "p0", "p1", "d0", "d1", "k0", "k1", "j0", "j1")
#: f's components and the non-constant entries of rows 2, 3 of [∂f/∂x | ∂f/∂q_r], per controller.
_F = {"pd": ("v0", "v1", "a0", "a1"), "pid": ("v0", "v1", "a0", "a1", "q0 - r0", "q1 - r1")}
_ROWS = {"pd": ("A20", "A21", "A22", "A23", "B20", "B21", "A30", "A31", "A32", "A33", "B30", "B31"),
         "pid": ("A20", "A21", "A22", "A23", "A24", "A25", "B20", "B21",
                 "A30", "A31", "A32", "A33", "A34", "A35", "B30", "B31")}
_STATE = {"pd": ("q0", "q1", "v0", "v1"), "pid": ("q0", "q1", "v0", "v1", "i0", "i1")}


# ----------------------------------------------------------------------------- the generator
def _calls(expr: str, name: str) -> list[tuple[int, int]]:
    """(start, end) spans of the ``name(...)`` calls in ``expr`` (balanced parentheses)."""
    spans, i = [], expr.find(name + "(")
    while i >= 0:
        depth, j = 0, i + len(name)
        while True:
            depth += {"(": 1, ")": -1}.get(expr[j], 0)
            if depth == 0:
                break
            j += 1
        spans.append((i, j + 1))
        i = expr.find(name + "(", j)
    return spans


def _lin_terms(body: str) -> list[tuple[str, str]]:
    """(per-cable constant, input) of each term ``c_k * x`` of a ``LIN(...)`` body."""
    terms = []
    for term in body.split("+"):
        c, x = (t.strip() for t in term.split("*"))
        if not c.endswith("_k") or _PER_CABLE.search(x):
            raise ValueError(f"LIN term {term.strip()!r} is not (per-cable constant) * (input)")
        terms.append((c.removesuffix("_k"), x))
    return terms


def _lin_bodies(controller: str) -> list[str]:
    """The ``LIN(...)`` bodies of :data:`PROGRAM` for one controller, in program order (the index of a
    body is the index of its constant matrix in :attr:`LoopEquations.lin_matrices`)."""
    bodies = []
    for _ref, _lhs, rhs in _statements(controller, unilateral=True, jac=True):
        bodies += [rhs[a + 4:b - 1] for a, b in _calls(rhs, "LIN")]
    return bodies


def _statements(controller: str, *, unilateral: bool, jac: bool) -> list[tuple[str, str, str]]:
    """(hoisting tag: "const", "ref" or "", lhs, rhs) of :data:`PROGRAM` for one variant."""
    out = []
    for tags, stmt in PROGRAM:
        t = set(tags.split())
        if ("pid" in t and controller != "pid") or ("pd" in t and controller != "pd") \
                or ("uni" in t and not unilateral) or ("jac" in t and not jac):
            continue
        lhs, rhs = (s.strip() for s in stmt.split("=", 1))
        out.append(("const" if "const" in t else "ref" if "ref" in t else "", lhs, rhs))
    return out


_PER_CABLE = re.compile(r"\b(\w+)_k\b")


def _cable(expr: str, suffix: str) -> str:
    """``expr`` with every per-cable name ``x_k`` renamed ``x_<suffix>``."""
    return _PER_CABLE.sub(lambda mt: f"{mt.group(1)}_{suffix}", expr)


def _scalar_lines(stmts, nc: int) -> list[str]:
    """Unrolled: a per-cable statement once per cable (``_k`` → ``_0`` …), SUM(e_k) → ((e_0) + (e_1) + …)
    (each term whole, then added in cable order, as the array form adds its columns)."""
    lines = []
    for lhs, rhs in stmts:
        for a, b in reversed(_calls(rhs, "LIN")):
            rhs = rhs[:a] + rhs[a + 3:]                 # LIN(c_k * x + …) → (c_k * x + …)
        for a, b in reversed(_calls(rhs, "SUM")):
            inner = rhs[a + 4:b - 1]
            rhs = rhs[:a] + "(" + " + ".join(f"({_cable(inner, str(k))})" for k in range(nc)) + ")" + rhs[b:]
        if _PER_CABLE.search(lhs):
            lines += [f"{_cable(lhs, str(k))} = {_cable(rhs, str(k))}" for k in range(nc)]
        else:
            lines.append(f"{lhs} = {rhs}")
    return lines


def _array_lines(stmts, nc: int, arrays: set[str], controller: str) -> list[str]:
    """Numpy: per-cable names are arrays over a last axis of cables (``_k`` → ``_c``); a cable-independent
    array (``arrays``: the inputs, then every global the program assigns) used in a per-cable expression
    gets a trailing axis; SUM(e_k) adds the columns of e_c in cable order; LIN(c_k * x + …) over
    consecutive inputs is one matrix product (``state[..., i:j] @ _L<index>``, see :func:`_lin_bodies`)."""
    lins = _lin_bodies(controller)
    sources = (("state", _STATE[controller]), ("q_ref", ("r0", "r1")))

    def matmul(body: str) -> str:
        xs = [x for _c, x in _lin_terms(body)]
        for src, names in sources:
            if xs[0] in names:
                i = names.index(xs[0])
                if tuple(xs) == names[i:i + len(xs)]:
                    return f"({src}[..., {i}:{i + len(xs)}] @ _L{lins.index(body)})"
        raise ValueError(f"LIN({body}) is not over consecutive inputs")

    lines: list[str] = []
    with_axis: set[str] = set()
    arrays = set(arrays)

    def cable_expr(expr: str) -> str:
        for g in sorted(arrays):
            word = re.compile(rf"\b{g}\b")
            if word.search(expr):
                if g not in with_axis:
                    lines.append(f"{g}__c = {g}[..., None]")
                    with_axis.add(g)
                expr = word.sub(f"{g}__c", expr)
        return _cable(expr, "c")

    for lhs, rhs in stmts:
        for a, b in reversed(_calls(rhs, "LIN")):
            rhs = rhs[:a] + matmul(rhs[a + 4:b - 1]) + rhs[b:]
        if _PER_CABLE.search(lhs):
            lines.append(f"{_cable(lhs, 'c')} = {cable_expr(rhs)}")
            continue
        for a, b in reversed(_calls(rhs, "SUM")):
            tmp = f"_s{len(lines)}"
            lines.append(f"{tmp} = {cable_expr(rhs[a + 4:b - 1])}")
            rhs = rhs[:a] + "(" + " + ".join(f"{tmp}[..., {k}]" for k in range(nc)) + ")" + rhs[b:]
        lines.append(f"{lhs} = {rhs}")
        with_axis.discard(lhs)
        if re.search(r"\b_s\d+\b", rhs) or any(re.search(rf"\b{g}\b", rhs) for g in arrays):   # (a constant stays a scalar)
            arrays.add(lhs)
    return lines


def _needed(stmts, outputs: set[str]) -> list[tuple[str, str, str]]:
    """The statements the names ``outputs`` depend on (per-cable names without their ``_k``)."""
    needed, kept = set(outputs), []
    for st in reversed(stmts):
        if st[1].removesuffix("_k") in needed:
            kept.append(st)
            needed |= {w.removesuffix("_k") for w in re.findall(r"[A-Za-z_]\w*", st[2])}
    return kept[::-1]


def _release(lines: list[str]) -> list[str]:
    """``lines`` with a ``del`` of every assigned name after its last use: an array form's temporaries are
    as large as the batch, and memory freed early is reused while still in cache (~2x on 5000 states)."""
    word = re.compile(r"[A-Za-z_]\w*")
    last: dict[str, int] = {}
    assigned: set[str] = set()
    for i, ln in enumerate(lines):
        lhs, _, rhs = ln.partition(" = ") if " = " in ln else ("", "", ln)
        for w in word.findall(rhs):
            last[w] = i
        for w in word.findall(lhs):
            assigned.add(w)
            last.setdefault(w, i)
    out = []
    for i, ln in enumerate(lines):
        target = ln.partition(" = ")[0]
        if word.fullmatch(target) and last[target] == i:
            continue                                      # an input the variant does not use
        out.append(ln)
        dead = sorted(w for w in assigned if last[w] == i)
        if dead and not ln.startswith("return"):
            out.append(f"del {', '.join(dead)}")
    return out


def _indent(lines: Sequence[str], n: int) -> str:
    return "".join(" " * n + ln + "\n" for ln in lines)


@lru_cache(maxsize=None)
def generated_source(form: str, controller: str, nc: int = 3, *, unilateral: bool = False, out: str = "f",
                     plant: bool = False) -> str:
    """The Python source of one evaluation path of :data:`PROGRAM` (``out``: "f", "jac", "jac_x" or "torques").

    scalar: a factory ``(*cable constants, m, inertia, R, b[, r0, r1]) -> fn`` binding the constants;
      ``fn(x, r0, r1)`` returns f as a list ("jac": (f, [∂f/∂x | ∂f/∂q_r] as one (n, n + 2) array));
      ``plant``: ``fn(q0, q1, v0, v1, i0, i1)`` for the fixed reference of the factory, a 6-tuple (PD:
      integral slots 0).
    array: ``fn(state, q_ref, cables, lins, m, inertia, R, b)`` (cables: the (nc,) arrays of
      :data:`CABLE_CONSTANTS`, lins: the matrices of the LIN sums, :attr:`LoopEquations.lin_matrices`)
      returns f stacked on the last axis ("jac": the tuple of the entries of :data:`_ROWS`, "jac_x"
      those of ∂f/∂x only; "torques": Γ, shape (..., nc)).
    """
    stmts = _statements(controller, unilateral=unilateral, jac=out in ("jac", "jac_x"))
    if out == "torques":
        stmts = _needed(stmts, {"gam"})
    elif out == "jac_x":
        stmts = _needed(stmts, {e for e in _ROWS[controller] if e.startswith("A")})
    consts = CABLE_CONSTANTS if controller == "pid" else CABLE_CONSTANTS[:9]
    state = _STATE[controller]
    f = ", ".join(_F[controller])
    if form == "scalar":
        up = {"const", "ref"} if plant else {"const"}
        hoisted = [s[1:] for s in stmts if s[0] in up]
        body = [s[1:] for s in stmts if s[0] not in up]
        args = ", ".join([f"{c}_{k}" for k in range(nc) for c in consts] + ["m", "inertia", "R", "b"]
                         + (["r0", "r1"] if plant else []))
        if plant:
            sig, unpack = "q0, q1, v0, v1, i0, i1", []
            ret = [f"return ({f}{', 0.0, 0.0' if controller == 'pd' else ''})"]
        else:
            sig, unpack = "x, r0, r1", [f"{', '.join(state)} = x"]
            if out == "jac":
                n = len(state)
                ret = ["J = _TEMPLATE.copy()", f"J.flat[{2 * (n + 2)}:{4 * (n + 2)}] = [{', '.join(_ROWS[controller])}]",
                       f"return [{f}], J"]
            else:
                ret = [f"return [{f}]"]
        return (f"def factory({args}):\n{_indent(_scalar_lines(hoisted, nc), 4)}"
                f"    def fn({sig}):\n{_indent(unpack + _scalar_lines(body, nc) + ret, 8)}    return fn\n")
    lins = _lin_bodies(controller)
    unpack = ([f"{v} = state[..., {i}]" for i, v in enumerate(state)] + ["r0 = q_ref[..., 0]", "r1 = q_ref[..., 1]"]
              + [f"{', '.join(c + '_c' for c in consts)} = cables"]
              + [f"{', '.join(f'_L{j}' for j in range(len(lins)))}, = lins"])
    lines = _array_lines([s[1:] for s in stmts], nc, set(state) | {"r0", "r1"}, controller)
    ret = {"jac": f"return ({', '.join(_ROWS[controller])},)", "torques": "return gam_c",
           "jac_x": f"return ({', '.join(e for e in _ROWS[controller] if e.startswith('A'))},)",
           "f": f"return np.stack([{f}], axis=-1)"}[out]
    return f"def fn(state, q_ref, cables, lins, m, inertia, R, b):\n{_indent(_release(unpack + lines + [ret]), 4)}"


@lru_cache(maxsize=None)
def _generate(form: str, controller: str, nc: int, *, unilateral: bool = False, out: str = "f",
              plant: bool = False) -> Callable:
    """Compile :func:`generated_source` (the scalar factory, or the array function)."""
    src = generated_source(form, controller, nc, unilateral=unilateral, out=out, plant=plant)
    ns: dict = {"np": np, "sqrt": math.sqrt if form == "scalar" else np.sqrt, "_TEMPLATE": _jacobian_template(
        len(_STATE[controller]))}
    if form == "array":
        ns["max"] = np.maximum
    name = f"<cdpr_stability.model.equations {form} {controller} {out}{' unilateral' if unilateral else ''}" \
           f"{' plant' if plant else ''}>"
    exec(compile(src, name, "exec"), ns)
    return ns["factory" if form == "scalar" else "fn"]


@lru_cache(maxsize=None)
def _jacobian_template(n: int) -> np.ndarray:
    """The constant entries of [∂f/∂x | ∂f/∂q_r]: q̇ = v, and (PID) İ = q − q_r."""
    J = np.zeros((n, n + 2))
    J[0, 2] = J[1, 3] = 1.0
    if n == 6:
        J[4, 0] = J[5, 1] = 1.0
        J[4, 6] = J[5, 7] = -1.0
    return J


# ----------------------------------------------------------------------------- bound equations
CableTable = tuple[tuple[float, ...], ...]


def cable_table(gains: Gains, winders) -> CableTable:
    """Per-cable tuples (w0, w1, Γ_c, Kp0, Kp1, Kd0, Kd1, Kr0, Kr1[, Ki0, Ki1]) (:data:`CABLE_CONSTANTS`)
    as floats (real parts)."""
    return tuple(tuple(float(np.real(v)) for v in row) for row in np.asarray(_cable_columns(gains, winders)).T)


def _cable_columns(gains: Gains, winders) -> tuple[np.ndarray, ...]:
    """The (nc,) arrays of :data:`CABLE_CONSTANTS` (Ki only for the PID); complex gains stay complex."""
    w = np.asarray(winders, dtype=float)
    cols = [w[:, 0], w[:, 1], np.asarray(gains.gamma_c)]
    for K in (gains.Kp, gains.Kd, gains.Kr) + ((gains.Ki,) if gains.Ki is not None else ()):
        K = np.asarray(K)
        cols += [K[:, 0], K[:, 1]]
    return tuple(cols)


class LoopEquations:
    """The closed-loop equations of :data:`PROGRAM` for one set of gains and physical constants.

    ``gains``, ``m``, ``inertia``, ``radius``, ``b`` may be complex (complex-step derivatives with
    respect to the design parameters): then only the array paths exist.  Real: the scalar fast paths
    (:meth:`rhs_floats`, :meth:`fjac_floats`, :meth:`plant_field`) are bound too.
    """

    def __init__(self, gains: Gains, m, inertia, radius, b, winders) -> None:
        self.gains = gains
        self.pid = gains.Ki is not None
        self.controller = "pid" if self.pid else "pd"
        self.n_states = 6 if self.pid else 4
        self.winders = np.asarray(winders, dtype=float)
        self.n_cables = len(self.winders)
        self.constants = (m, inertia, radius, b)
        self.cables = _cable_columns(gains, self.winders)
        #: per LIN(c_k * x + …) of the program (:func:`_lin_bodies`): the matrix [c…] (one row per term,
        #: one column per cable) of the array form's matrix product
        named = dict(zip(CABLE_CONSTANTS, self.cables))
        self.lin_matrices = tuple(np.stack([named[c] for c, _x in _lin_terms(body)])
                                  for body in _lin_bodies(self.controller))
        self.real = all(np.isrealobj(c) for c in self.cables) and not any(isinstance(v, complex) or np.iscomplexobj(v)
                                                                          for v in self.constants)
        self._rhs_array = _generate("array", self.controller, self.n_cables)
        self._jac_array = _generate("array", self.controller, self.n_cables, out="jac")
        if self.real:
            flat = [float(v) for row in cable_table(gains, self.winders) for v in row]
            self._flat = flat + [float(v) for v in self.constants]
            self.rhs_floats: Callable[[Sequence[float], float, float], list[float]] = \
                _generate("scalar", self.controller, self.n_cables)(*self._flat)
            self.fjac_floats: Callable[[Sequence[float], float, float], tuple[list[float], np.ndarray]] = \
                _generate("scalar", self.controller, self.n_cables, out="jac")(*self._flat)

    # -------------------------------------------------------------- array paths (broadcasting, complex)
    def rhs(self, state, q_ref, *, unilateral: bool = False) -> np.ndarray:
        """f(state, q_r), broadcasting over leading dimensions; ``unilateral``: Γ_k ← max(Γ_k, 0)."""
        fn = _generate("array", self.controller, self.n_cables, unilateral=True) if unilateral else self._rhs_array
        return fn(np.asarray(state), np.asarray(q_ref), self.cables, self.lin_matrices, *self.constants)

    def jacobians(self, state, q_ref) -> tuple[np.ndarray, np.ndarray]:
        """(∂f/∂x (..., n, n), ∂f/∂q_r (..., n, 2)), broadcasting over leading dimensions."""
        J = self._assemble(self._jac_array(np.asarray(state), np.asarray(q_ref), self.cables, self.lin_matrices,
                                           *self.constants), self.n_states + 2)
        return J[..., :self.n_states], J[..., self.n_states:]

    def jacobian_state(self, state, q_ref) -> np.ndarray:
        """∂f/∂x (..., n, n) alone (the Newton steps of a batch: the ∂f/∂q_r entries are not computed)."""
        fn = _generate("array", self.controller, self.n_cables, out="jac_x")
        return self._assemble(fn(np.asarray(state), np.asarray(q_ref), self.cables, self.lin_matrices,
                                 *self.constants), self.n_states)

    def _assemble(self, entries: Sequence[np.ndarray], width: int) -> np.ndarray:
        """The (..., n, width) matrix of rows 2, 3 ``entries`` (row by row) and the constant rows of
        :func:`_jacobian_template`."""
        entries = np.broadcast_arrays(*entries)
        n = self.n_states
        J = np.empty(entries[0].shape + (n, width), dtype=np.result_type(*entries))
        J[...] = _jacobian_template(n)[:, :width]
        half = len(entries) // 2
        for j in range(width):
            J[..., 2, j] = entries[j]
            J[..., 3, j] = entries[half + j]
        return J

    def torques(self, state, q_ref, *, unilateral: bool = False) -> np.ndarray:
        """Γ = Γ_c + Kp q + Kd q̇ + Kr q_r (+ Ki I) [N m] (``unilateral``: max(Γ, 0)), shape (..., n_cables)."""
        fn = _generate("array", self.controller, self.n_cables, unilateral=unilateral, out="torques")
        state, q_ref = np.asarray(state), np.asarray(q_ref)
        gam = fn(state, q_ref, self.cables, self.lin_matrices, *self.constants)
        shape = np.broadcast_shapes(state.shape[:-1], q_ref.shape[:-1]) + (self.n_cables,)
        return gam if gam.shape == shape else np.broadcast_to(gam, shape).copy()

    # -------------------------------------------------------------- scalar paths (one real state)
    def plant_field(self, q_ref: tuple[float, float], unilateral: bool = False
                    ) -> Callable[[float, float, float, float, float, float], tuple[float, ...]]:
        """f(x, y, ẋ, ẏ, I_x, I_y) -> 6-tuple for the fixed reference q_r (the real-time integrator's
        field: a 6-slot state for both controllers, the PD's integral slots stay 0)."""
        if not self.real:
            raise TypeError("the plant field needs real gains and constants")
        factory = _generate("scalar", self.controller, self.n_cables, unilateral=unilateral, plant=True)
        return factory(*self._flat, float(q_ref[0]), float(q_ref[1]))

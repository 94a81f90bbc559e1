"""Issue 18: a usable domain for every configuration the plant accepts, checked against an independent
classification written here (no domain code): the equilibrium continued from the centre along each ray
by the model's scalar Newton (``ClosedLoop.solve_equilibrium``) with warm starts and step halving, its
eigenvalues, its winding torques and the winder triangle (edge distances from the winders' coordinates).

Properties, per configuration (a grid and seeded random draws: both controllers, ω0 ∈ [0.05, 20] rad/s,
m ∈ [0.1, 10] kg, b, ξ, C_moy):

* the domain computes (no error), its boundary is a closed simple polygon around the centre; or the
  configuration is refused (:class:`NoUsableDomainError`, the domain does not hold the 0.1 mm disc about
  the centre) and the independent march confirms an r* below the disc's radius;
* no false inside (the safety property): every grid point the domain calls inside is stable, tension
  feasible and in the workspace by the independent check;
* along rays whose end is a stability or tension limit the radius agrees with the independent r* to
  2e-3 relative.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from cdpr_stability.domain import BoundaryKind, compute_domain, polyline_radial
from cdpr_stability.domain.errors import NoUsableDomainError
from cdpr_stability.model import CDPRParams, ClosedLoop, EquilibriumNotFoundError


# ----------------------------------------------------------------------------- independent classification
def _edges(winders: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Signed distances of p to the three edges of the triangle, > 0 inside: for the edge (A_i, A_j)
    opposite A_k, n·(p − A_i) with n the unit normal pointing to A_k."""
    out = []
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        t = winders[j] - winders[i]
        n = np.array([-t[1], t[0]]) / np.hypot(*t)
        if n @ (winders[k] - winders[i]) < 0:
            n = -n
        out.append(float(n @ (p - winders[i])))
    return np.array(out)


class Independent:
    """State of the centre-connected equilibrium along one ray, marched with warm starts."""

    def __init__(self, cl: ClosedLoop, gamma_min: float = 0.0):
        self.cl, self.gamma_min = cl, gamma_min
        self.W = np.asarray(cl.winders, dtype=float)
        self.sign0 = np.sign(np.linalg.det(cl.jacobian_state(np.zeros(cl.n_states), np.zeros(2))))

    def _newton(self, q, x):
        try:
            xn = self.cl.solve_equilibrium(q, guess=x)
        except EquilibriumNotFoundError:
            return None
        if not np.all(np.isfinite(xn)) or np.max(np.abs(self.cl.rhs(xn, q))) > 1e-11:
            return None
        if np.sign(np.linalg.det(self.cl.jacobian_state(xn, q))) != self.sign0:
            return None
        return xn

    def margins(self, x, q) -> np.ndarray:
        """What must stay > 0 on the way out: −max Re λ (the eigenvalue nearest the imaginary axis),
        det ∂f/∂x with the centre's sign (a real eigenvalue crossing 0), the smallest torque above the
        floor, the smallest edge distance of the equilibrium and of the reference."""
        A = self.cl.jacobian_state(x, q)
        return np.array([-np.max(np.linalg.eigvals(A).real), self.sign0 * np.linalg.det(A),
                         np.min(self.cl.winding_torques(x, q)) - self.gamma_min + 1e-300,
                         np.min(_edges(self.W, x[0:2])), np.min(_edges(self.W, q)) + 1e-300])

    def good(self, x, q) -> bool:
        return bool(np.all(self.margins(x, q) > 0))

    def first_failure(self, phi: float, r_max: float, n: int = 200) -> float:
        """r* on the ray φ: the first r where the connected equilibrium is lost, unstable, tension
        infeasible or out of the triangle (bisected to 1e-9 relative); r_max if none before it.

        Steps of at most r_max/n, halved before the branch counts as lost, and at most half the distance
        at which a margin (:meth:`margins`) would reach zero by its slope over the last step: a crossing
        (or two of det's within one step) is approached, not stepped over."""
        e = np.array([np.cos(phi), np.sin(phi)])
        x, r = np.zeros(self.cl.n_states), 0.0
        h0 = r_max / n
        m = self.margins(x, 0.0 * e)
        h_next = min(h0, 1e-6 * r_max)
        while r < r_max:
            h = min(h_next, r_max - r)
            xn = None
            for _ in range(10):                      # halve the step before the branch counts as lost
                xn = self._newton((r + h) * e, x)
                if xn is not None:
                    break
                h *= 0.5
            if xn is None or not self.good(xn, (r + h) * e):
                lo, hi = r, r + h
                while hi - lo > 1e-9 * max(lo, 1e-12):
                    c = 0.5 * (lo + hi)
                    xc = self._newton(c * e, x)
                    if xc is not None and self.good(xc, c * e):
                        lo, x = c, xc
                    else:
                        hi = c
                return 0.5 * (lo + hi)
            m_new = self.margins(xn, (r + h) * e)
            slope = (m_new - m) / h
            falling = slope < 0
            reach = np.min(m_new[falling] / -slope[falling]) if falling.any() else np.inf
            h_next = max(min(h0, 2 * h, 0.5 * reach), 1e-7 * r_max)
            r, x, m = r + h, xn, m_new
        return r_max

    def inside(self, q: np.ndarray, n: int = 40) -> bool:
        """Whether the reference q is stable, feasible and in the workspace (continued from the centre)."""
        r = float(np.hypot(*q))
        if r == 0.0:
            return True
        phi = float(np.arctan2(q[1], q[0]))
        return self.first_failure(phi, r, n=n) >= r * (1 - 1e-12)


# ----------------------------------------------------------------------------- configurations
def _configurations():
    grid = [("pid", 1.0, {}), ("pid", 5.0, {}), ("pd", 1.2, {}), ("pd", 3.0, {}), ("pid", 0.05, {}),
            ("pd", 20.0, {}), ("pid", 1.0, {"min_tension": 0.5}), ("pd", 3.0, {"min_tension": 0.3})]
    rng = np.random.default_rng(18)
    draws = []
    # CDPR_DOMAIN_DRAWS=N: N random configurations instead of 5 (a longer, off-suite run)
    for _ in range(int(os.environ.get("CDPR_DOMAIN_DRAWS", "5"))):
        kind = "pid" if rng.random() < 0.5 else "pd"
        w = float(np.exp(rng.uniform(np.log(0.05), np.log(20.0))))
        over = {"m": float(np.exp(rng.uniform(np.log(0.1), np.log(10.0)))), "b": float(rng.uniform(0.0, 2.0)),
                "xi": float(rng.uniform(0.3, 1.2)), "c_moy": float(np.exp(rng.uniform(np.log(0.01), np.log(0.5))))}
        draws.append((kind, round(w, 4), {k: round(v, 4) for k, v in over.items()}))
    return grid + draws


CONFIGS = _configurations()


def _simple_closed(V: np.ndarray) -> bool:
    """No two non-adjacent edges of the closed polygon V intersect (sweep over pairs, vectorised)."""
    A, B = V, np.roll(V, -1, axis=0)
    N = len(V)

    def cross(o, a, b):
        return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])

    for i in range(N):
        j = np.arange(i + 2, N) if i > 0 else np.arange(2, N - 1)
        if not j.size:
            continue
        d1 = cross(A[i], B[i], A[j])
        d2 = cross(A[i], B[i], B[j])
        d3 = cross(A[j], B[j], A[i][None])
        d4 = cross(A[j], B[j], B[i][None])
        if np.any((d1 * d2 < 0) & (d3 * d4 < 0)):
            return False
    return True


@pytest.fixture(scope="module", params=CONFIGS, ids=lambda c: f"{c[0]}-{c[1]}-" + "-".join(f"{k}{v}" for k, v in c[2].items()))
def domain(request):
    kind, w, over = request.param
    over = dict(over)
    t_min = over.pop("min_tension", 0.0)
    params = CDPRParams(**over)
    cl = ClosedLoop(params, kind, w)
    try:
        return compute_domain(params, kind, w, min_tension=t_min), cl, t_min * params.radius
    except NoUsableDomainError as refusal:
        # the plant refuses a configuration whose domain does not hold the disc of 1e-4 × the farthest
        # winder's distance about the centre (PID ω0 = 0.07 and PD ω0 = 0.09 draws: r* ~ 3e-5 m)
        return refusal, cl, t_min * params.radius


def _refused(dom) -> bool:
    if isinstance(dom, NoUsableDomainError):
        pytest.skip(f"refused ({dom}); the refusal is checked in the polygon test")
    return False


def test_the_domain_is_a_closed_simple_polygon_around_the_centre(domain):
    dom, cl, gamma_min = domain
    if isinstance(dom, NoUsableDomainError):
        # a refusal must be right: the independent march finds r* below the disc's radius on some ray
        rho = 1e-4 * float(np.max(np.hypot(*np.asarray(cl.winders, dtype=float).T)))
        ind = Independent(cl, gamma_min)
        r_ind = [ind.first_failure(float(t), 2 * rho) for t in np.linspace(-np.pi, np.pi, 64, endpoint=False)]
        assert min(r_ind) < rho, (str(dom), min(r_ind), rho)
        return
    V = dom.vertices
    assert len(V) >= 3 and np.all(np.isfinite(V)) and np.all(dom.r > 0)
    assert np.all(np.diff(dom.theta) > 0) and dom.theta[-1] - dom.theta[0] < 2 * np.pi
    assert dom.area > 0
    assert dom.index.inside(np.zeros((1, 2)))[0]
    assert _simple_closed(V)
    assert dom.certification.certified


def test_no_point_the_domain_calls_inside_is_unstable_infeasible_or_out_of_the_workspace(domain):
    dom, cl, gamma_min = domain
    _refused(dom)
    ind = Independent(cl, gamma_min)
    rng = np.random.default_rng(1)
    # points just inside the boundary (the hardest for a false inside) and spread over the domain
    th = rng.uniform(-np.pi, np.pi, 24)
    rb = polyline_radial(dom.vertices, th)
    frac = np.concatenate([rng.uniform(0.97, 0.999, 12), rng.uniform(0.05, 0.97, 12)])
    P = (rb * frac)[:, None] * np.stack([np.cos(th), np.sin(th)], axis=1)
    inside = dom.index.inside(P)
    assert inside.all()        # the polygon's own interior: the index agrees with the radial function
    # and a grid over the domain's bounding box: the points the margin index calls inside
    lo, hi = dom.vertices.min(axis=0), dom.vertices.max(axis=0)
    g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 9), np.linspace(lo[1], hi[1], 9)), axis=-1).reshape(-1, 2)
    # strictly inside: a grid node can fall on the boundary itself (the bounding box's extreme vertex),
    # which is the limit, bracketed to 1e-9 r, not an inside point
    G = g[dom.margin(g)[0] > 1e-9]
    assert len(G) >= 10
    P = np.vstack([P, G])
    wrong = [tuple(np.round(p, 5)) for p in P if not ind.inside(p)]
    assert not wrong, f"called inside but not stable / feasible / in the workspace: {wrong}"


def test_the_radius_agrees_with_the_independent_classification_where_stability_or_tension_binds(domain):
    dom, cl, gamma_min = domain
    _refused(dom)
    ind = Independent(cl, gamma_min)
    k = dom.kinds
    binding = np.isin(k, (BoundaryKind.FOLD, BoundaryKind.HOPF, BoundaryKind.TENSION))
    # vertices away from any switch of the kind (a corner), a spread of them
    same = (k == np.roll(k, 1)) & (k == np.roll(k, -1)) & (np.roll(k, 2) == k) & (np.roll(k, -2) == k)
    idx = np.flatnonzero(binding & same)
    if not idx.size:
        # the whole boundary is the workspace: the domain is the triangle, as the independent march says
        th = np.linspace(-np.pi, np.pi, 7)[:-1] + 0.1
        r_dom = polyline_radial(dom.vertices, th)
        for t, rd in zip(th, r_dom):
            r_ind = ind.first_failure(float(t), 1.2 * float(rd))
            assert abs(r_ind - rd) <= 2e-3 * rd, (np.degrees(t), r_ind, rd)
        return
    pick = idx[np.linspace(0, idx.size - 1, min(6, idx.size)).astype(int)]
    for i in pick:
        r_ind = ind.first_failure(float(dom.theta[i]), 1.5 * float(dom.r[i]))
        assert abs(r_ind - dom.r[i]) <= 2e-3 * dom.r[i], (np.degrees(dom.theta[i]), BoundaryKind(k[i]).name,
                                                          r_ind, dom.r[i])


@pytest.mark.parametrize("deg, winder", [(0.0, 0), (30.0, 0), (150.0, 1), (-90.0, 2)])
def test_a_branch_that_runs_into_a_winder_is_a_workspace_end_not_a_bifurcation(deg, winder):
    """PD ω0 = 1.2: the equilibrium bends toward the nearer winder and reaches it (the model is singular
    there: d_k = 0) while still stable; both ray computations say WORKSPACE, at the r where the independent
    march loses the branch, with the last equilibrium at that winder."""
    from cdpr_stability.domain import continue_ray, ray_oracle

    cl = ClosedLoop(CDPRParams(), "pd", 1.2)
    phi = np.radians(deg)
    r_ind = Independent(cl).first_failure(phi, 1.0)
    o = ray_oracle(cl, phi)
    assert o.kind is BoundaryKind.WORKSPACE
    assert np.hypot(*(o.state[0:2] - np.asarray(cl.winders)[winder])) < 1e-3
    assert abs(o.r - r_ind) <= 1e-4 * r_ind
    rb = continue_ray(cl, phi, r_max=1.0)
    assert rb.first_loss_kind is BoundaryKind.WORKSPACE
    assert abs(rb.first_loss_r - r_ind) <= 1e-4 * r_ind
    # away from the winders the kinds are the bifurcations' (+y: the pitchfork of the symmetric ray)
    assert ray_oracle(cl, np.pi / 2).kind is BoundaryKind.BRANCH_POINT

"""Issue 18 safety: the ray marches never step over a loss of stability that the eigenvalues announce.

* PD ω0 = 2.0306, m = 0.9427, b = 1.4519, ξ = 0.9782, C_moy = 0.161 (a random draw of the property test)
  on the ray 38°: the equilibrium runs toward a winder and ends at a fold at r ≈ 0.27632 (dq/dr ≈ 20 already
  3 mm before it).  A fixed step of 1e-4 with a jump limit of 20 steps took the fast motion for a branch
  point at 0.27360; the batched march stopped short of the fold where its Newton could not follow
  (0.27543 at 38°, 0.27799 at 40.5°).  Every ray computation must now give the fold of the independent
  march of ``test_domain_every_configuration`` (a different Newton, its own step rule).
* An unstable sliver ~1.8 mm deep over ~1° of arc, built into the same closed loop (negative damping
  κ·b(q_r)·q̇ with a smooth bump b: the equilibria are unchanged, only their stability): a march with a
  fixed step of 1 cm steps over it (the code before this test did, at 38°); the rays and the interior
  certification must see it, and the certification also in a traced domain (PD ω0 = 0.8's fold curve).
"""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_stability.domain import BoundaryKind, certify_interior, compute_domain, polyline_radial, ray_oracle
from cdpr_stability.domain.radial import march_rays
from cdpr_stability.model import CDPRParams, ClosedLoop
from test_domain_every_configuration import Independent

PARAMS = CDPRParams(m=0.9427, b=1.4519, xi=0.9782, c_moy=0.161)
OMEGA0 = 2.0306
PHI = np.radians(38.0)


class SliverLoop(ClosedLoop):
    """The closed loop plus κ b(q_r) q̇ on the accelerations, b = exp(−((s − r0)/w_r)² − (t/(r0 w_φ))²)
    with s, t the reference's coordinates along and across the ray φ0: equilibria unchanged (q̇ = 0),
    their damping reduced near (r0, φ0).  The Jacobians by complex step through this rhs, so every
    computation (scalar Newton, eigenvalues, batched tools) sees the same model."""

    r0, phi0, w_r, w_phi, kappa = 0.2, PHI, 0.01, np.radians(1.0), 3.65

    def rhs(self, state, q_ref, *, unilateral=False):
        f = super().rhs(state, q_ref, unilateral=unilateral)
        q = np.asarray(q_ref)
        c, s = np.cos(self.phi0), np.sin(self.phi0)
        along, across = q[..., 0] * c + q[..., 1] * s, q[..., 1] * c - q[..., 0] * s
        bump = np.exp(-((along - self.r0) / self.w_r) ** 2 - (across / (self.r0 * self.w_phi)) ** 2)
        add = np.zeros_like(f)
        add[..., 2:4] = self.kappa * bump[..., None] * np.asarray(state)[..., 2:4]
        return f + add

    def jacobians(self, state, q_ref):
        x, q = np.asarray(state, dtype=float), np.asarray(q_ref, dtype=float)
        n, h = x.shape[-1], 1e-30
        A = np.stack([self.rhs(x + 1j * h * np.eye(n)[j], q).imag / h for j in range(n)], axis=-1)
        B = np.stack([self.rhs(x, q + 1j * h * np.eye(2)[j]).imag / h for j in range(2)], axis=-1)
        return A, B


@pytest.fixture(scope="module")
def plain_domain():
    return compute_domain(PARAMS, "pd", OMEGA0)


def test_every_ray_computation_reaches_the_fold_of_the_independent_march(plain_domain):
    cl = ClosedLoop(PARAMS, "pd", OMEGA0)
    r_ind = Independent(cl).first_failure(PHI, 0.4)
    assert 0.27 < r_ind < 0.28
    for dr in (1e-4, 0.002):
        o = ray_oracle(cl, PHI, dr=dr)
        assert o.kind is BoundaryKind.FOLD and abs(o.r - r_ind) <= 1e-6 * r_ind, (dr, o.r, o.kind)
    # batched with neighbours (the batch's step grid once decided where Newton gave up)
    th = np.radians(np.arange(36.0, 41.01, 0.5))
    r_lo, r_hi, _X = march_rays(cl, th, 0.0, dr=0.01)
    some = [0, 3, 6, 9]                            # 36°, 37.5°, 39°, 40.5° (40.5° stopped 0.5 mm short)
    r_each = [Independent(cl).first_failure(float(th[i]), 0.4) for i in some]
    np.testing.assert_allclose(r_lo[some], r_each, rtol=1e-6)
    d = plain_domain
    i = int(np.argmin(np.abs(d.theta - PHI)))
    assert abs(d.theta[i] - PHI) < 1e-9 and d.kinds[i] == BoundaryKind.FOLD
    assert abs(d.r[i] - r_ind) <= 1e-6 * r_ind


def test_the_built_sliver_is_thin_and_a_fixed_step_of_1_cm_can_miss_it():
    """The premise: on the 38° ray the sliver loop is unstable only on an interval ~1.8 mm long,
    inside the plain domain (so a fixed step of 1 cm, which lands in it with odds ~1/5, steps over it)."""
    cl = SliverLoop(PARAMS, "pd", OMEGA0)
    e = np.array([np.cos(PHI), np.sin(PHI)])
    x = np.zeros(4)
    for r in np.arange(5e-3, 0.195, 5e-3):
        x = cl.solve_equilibrium(r * e, guess=x)
    rs = np.arange(0.195, 0.205, 5e-5)
    unstable = []
    for r in rs:
        x = cl.solve_equilibrium(r * e, guess=x)
        unstable.append(np.max(np.linalg.eigvals(cl.jacobian_state(x, r * e)).real) >= 0)
    bad = rs[np.array(unstable)]
    assert bad.size and 1e-3 < bad.max() - bad.min() < 3e-3
    assert not unstable[0] and not unstable[-1]


def test_the_rays_stop_at_the_sliver():
    cl = SliverLoop(PARAMS, "pd", OMEGA0)
    r_ind = Independent(cl).first_failure(PHI, 0.4)
    assert 0.195 < r_ind < 0.2                    # the independent march sees the sliver
    th = np.radians([37.5, 38.0, 38.5])
    r_lo, _r_hi, _X = march_rays(cl, th, 0.0, dr=0.01)
    assert abs(r_lo[1] - r_ind) <= 1e-6 * r_ind
    o = ray_oracle(cl, PHI, dr=0.01)
    assert o.kind is BoundaryKind.HOPF             # the reduced damping lets a complex pair cross
    assert abs(o.r - r_ind) <= 1e-6 * r_ind


def test_the_certification_finds_the_sliver_inside_a_domain_that_covers_it(plain_domain):
    V = plain_domain.vertices
    assert polyline_radial(V, np.array([PHI]))[0] > 0.27      # the plain domain covers the sliver
    assert certify_interior(ClosedLoop(PARAMS, "pd", OMEGA0), V).certified
    cert = certify_interior(SliverLoop(PARAMS, "pd", OMEGA0), V)
    assert not cert.certified
    centre = SliverLoop.r0 * np.array([np.cos(PHI), np.sin(PHI)])
    assert np.min(np.hypot(*(cert.pockets - centre).T)) < 5e-3


def test_the_certification_finds_a_sliver_inside_a_traced_domain(params, domains):
    """The traced path (PD ω0 = 0.8: the fold curve, 1074 vertices) with a sliver 1.45 mm deep at
    r = 0.09 m on 38° (κ = 1.1; the domain reaches 0.108 m there): the certification's vertex rays
    walk into it."""
    d = domains["pd"]
    assert d.info["boundary_curve"] == "fold"
    cl = SliverLoop(params, "pd", 0.8)
    cl.r0, cl.kappa = 0.09, 1.1
    r_ind = Independent(cl).first_failure(PHI, 0.2)
    assert 0.088 < r_ind < 0.09 < polyline_radial(d.vertices, np.array([PHI]))[0]
    cert = certify_interior(cl, d.vertices)
    assert not cert.certified
    assert np.min(np.hypot(*(cert.pockets - cl.r0 * np.array([np.cos(PHI), np.sin(PHI)])).T)) < 5e-3
